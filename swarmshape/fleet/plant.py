"""The central controller's plant: a fleet of robots over the network, stepped on the fleet clock.

:class:`FleetPlant` is the :class:`~swarmshape.runtime.Plant` of
``swarmshape fleet run``. A :class:`~swarmshape.runtime.Mission` drives it
exactly as it drives the simulator; each plant step of ``run.dt``

* **sense**: the messages accepted since the last step update a
  :class:`~swarmshape.fleet.tracker.RobotTracker` — encoder odometry pulled
  toward the camera's poses (the vision loop), the latest sonar ranges, and
  liveness: a robot silent past ``timeouts.failure`` raises a
  :class:`~swarmshape.events.LinkLost` (``failure_detected``) and one heard
  again a :class:`~swarmshape.events.Readmitted`. Sonar ranges (from the
  rim, metres) become the scenario's readings (from the centre, its units)
  and world-frame hit points along the scenario's sensor angles;
* **apply**: the strategy's commands become wheel speeds for a differential
  drive (the simulator's unicycle mapping, :meth:`~swarmshape.world.dynamics.Unicycle.velocity_to_wheels`),
  one :class:`~swarmshape.fleet.messages.Command` per robot; then the plant
  waits for the next step (:class:`~swarmshape.fleet.clock.Pacer`, which
  counts overruns);
* **truth**: the monitors' true state — a simulated fleet's world process
  publishes it (:class:`~swarmshape.fleet.messages.WorldTruth`); without
  one the estimates stand in. With it, the pose estimates of encoders
  alone, camera alone and the vision loop are judged against it
  (:class:`~swarmshape.fleet.estimates.EstimateLog`: ``summary.json``'s
  ``estimate_error_*`` keys and ``estimates.npz``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import SwarmshapeError
from ..events import LinkLost, Readmitted
from ..runtime import Monitor, Plant, Truth
from ..world import AgentState, Reading, World, ray_angles
from ..world.dynamics import Unicycle
from .clock import FleetClock, Pacer
from .estimates import EstimateLog
from .messages import Command, WorldTruth
from .robot import BODY_STEP
from .sonpi import limit_wheels
from .tracker import RobotTracker

__all__ = ["FleetPlant", "FleetMonitor", "FleetError", "START_TIMEOUT"]

#: Wall seconds the central controller waits for every robot to be heard and seen by the camera
#: (processes start in wall time, whatever the fleet clock's scale) ...
START_TIMEOUT = 20.0
#: ... or this many per robot when more (a simulated fleet's processes start on the same cores).
START_PER_ROBOT = 3.0
#: Frames of ``estimates.npz`` at most when the scenario sets no ``record_every`` (the recorder's budget).
ESTIMATE_FRAMES = 1000
#: Turn gain of the velocity-to-wheels mapping [1/s] (the simulator's unicycle default).
TURN_GAIN = 4.0


#: A sonar echo within this many body radii of another robot's estimated centre is that robot.
#: A body reflects at one radius from its centre; the rest covers the pose estimate's error
#: (camera noise and odometry between frames) and the cone's width at short range.
ROBOT_ECHO_BODIES = 2.0


def robot_echo(hits: np.ndarray, positions: np.ndarray, radius: float) -> np.ndarray:
    """``(N, S)`` bool: hit points ``(N, S, 2)`` within ``radius`` of another robot's position ``(N, 2)``.

    Real sonars hear the other robots' bodies; the strategies' readings are
    obstacles (the simulator's rays pass through agents), so the central
    controller, which knows where every robot is, drops the echoes its
    robots explain.
    """
    n = len(positions)
    d = hits[:, :, None, :] - positions[None, None, :, :]  # (N, S, N, 2)
    near = np.einsum("isjk,isjk->isj", d, d) <= radius * radius
    near &= ~np.eye(n, dtype=bool)[:, None, :]
    return near.any(axis=2) & np.all(np.isfinite(hits), axis=-1)


class FleetError(SwarmshapeError):
    """The fleet cannot run the mission (robots that never answered, a fleet that does not match)."""


class FleetPlant(Plant):
    """Robots over the fleet network, as the central controller sees them.

    Parameters
    ----------
    scenario
        Validated scenario; ``swarm.count`` must equal the fleet's robots
        (row ``k`` of every array is ``fleet.robots[k]``).
    fleet
        Validated fleet file.
    link
        The central controller's :class:`~swarmshape.fleet.transport.FleetLink`.
    clock
        The fleet clock.
    gain
        The vision loop's gain per camera frame (:func:`~swarmshape.fleet.sonpi.fuse_pose`).
    start_timeout
        Wall seconds to wait for every robot at :meth:`reset`; default
        :data:`START_TIMEOUT`, or :data:`START_PER_ROBOT` per robot when more.
    """

    def __init__(self, scenario, fleet, *, link, clock: FleetClock, gain: float = 0.3,
                 start_timeout: float | None = None):
        if scenario.swarm.count != len(fleet.robots):
            raise FleetError(f"robots: the fleet has {len(fleet.robots)} robots, the scenario "
                             f"{scenario.name!r} {scenario.swarm.count} agents")
        self.scenario = scenario
        self.fleet = fleet
        self.link = link
        self.clock = clock
        self.gain = gain
        self.start_timeout = (start_timeout if start_timeout is not None
                              else max(START_TIMEOUT, START_PER_ROBOT * len(fleet.robots)))
        self.unit_ = scenario.units_per_metre
        self.ids_ = [r.id for r in fleet.robots]
        self.row_ = {r: k for k, r in enumerate(self.ids_)}
        b0 = fleet.robots[0].body
        self.wheel_radius_ = np.array([r.body.wheel_radius for r in fleet.robots]) * self.unit_
        self.drive_ = Unicycle(max_speed=float(scenario.swarm.max_speed), wheel_base=b0.axle * self.unit_,
                               max_turn_rate=float(scenario.swarm.max_turn_rate), turn_gain=TURN_GAIN)
        self.dt = float(scenario.run.dt)
        self.body_radius = float(scenario.swarm.body_radius)
        self.world = World(scenario)  # the known map, for the figures (the true state is the world process's)
        se = scenario.sensors
        self.sensor_ = (se.count, se.spacing, se.offset, float(se.range_min), float(se.range_max))

    # ------------------------------------------------------------------ clock
    @property
    def t(self) -> float:
        return self.t_

    def estimate_errors(self) -> dict[str, float]:
        """The delay and the position error the controllers should allow for over this fleet.

        ``command_delay``: a command reaches its robot after the link's
        latency and jitter (the fleet file's faults, the worst robot's) and
        acts at the robot's next loop tick, up to ``BODY_STEP`` later.
        ``position_error``: the camera's position noise (sd, in scenario
        units) stands for the estimate's error (the vision loop pulls the
        estimate toward the camera's poses); 0 without a camera.
        """
        faults = [self.fleet.faults_for(r) for r in self.ids_]
        link = max(f.latency + f.jitter for f in faults)
        cam = self.fleet.camera
        noise = cam.position_noise * self.unit_ if cam is not None else 0.0
        return {"command_delay": link + BODY_STEP, "position_error": float(noise)}

    @property
    def steps(self) -> int:
        return self.step_

    # ------------------------------------------------------------------ start
    def reset(self, rng_start, rng_sense, rng_fault) -> None:
        """Wait until every robot has been heard and seen by the camera, then start the mission clock."""
        b = self.fleet.robots[0].body
        self.tracker_ = RobotTracker(self.ids_, sonars=self.sensor_[0], wheel_radius=b.wheel_radius, axle=b.axle,
                                     ticks_per_rev=b.ticks_per_rev, timeout=self.fleet.timeouts.failure,
                                     gain=self.gain, time_scale=self.clock.time_scale)
        run = self.scenario.run
        every = run.record_every or max(1, math.ceil(run.max_time / self.dt / ESTIMATE_FRAMES))
        self.estimates_ = EstimateLog(self.ids_, record_every=every,
                                      sonars=self.sensor_[0], wheel_radius=b.wheel_radius, axle=b.axle,
                                      ticks_per_rev=b.ticks_per_rev, timeout=self.fleet.timeouts.failure,
                                      time_scale=self.clock.time_scale)
        self.truth_msg_: WorldTruth | None = None
        self.wait_for_robots()
        self.pacer_ = Pacer(self.clock, self.dt)
        self.t0_ = self.clock.now()
        self.t_ = 0.0
        self.step_ = 0
        self.seq_ = 0
        n = len(self.ids_)
        self.wheels_ = np.zeros((n, 2))
        pos, head = self._estimated()
        self.state_ = AgentState(pos, np.zeros((n, 2)), head)
        self.true_prev_: np.ndarray | None = None
        self.displacement_ = np.zeros((n, 2))
        self.commands_sent_ = 0
        self.pacer_.tick()

    def wait_for_robots(self) -> None:
        """Poll until every robot is heard and has a pose; :class:`FleetError` naming the silent ones."""
        deadline = time.monotonic() + self.start_timeout
        while True:
            self._take(self.link.poll())
            now = self.clock.now()
            self.tracker_.update(now)
            ready = self.tracker_.alive & np.all(np.isfinite(self.tracker_.poses), axis=1)
            if ready.all():
                return
            if time.monotonic() > deadline:
                missing = [self.ids_[k] for k in np.flatnonzero(~ready)]
                raise FleetError(f"robots: {missing} not heard from (or not seen by the camera) within "
                                 f"{self.start_timeout:g} s")
            self.clock.sleep_until(now + 0.05)

    def _take(self, messages) -> None:
        now = self.clock.now()
        for m in messages:
            if isinstance(m, WorldTruth):
                if self.truth_msg_ is None or m.t_world >= self.truth_msg_.t_world:
                    self.truth_msg_ = m
            else:
                self.tracker_.on_message(m, now)
                self.estimates_.on_message(m, now)

    def _estimated(self) -> tuple[np.ndarray, np.ndarray]:
        """Estimated positions (scenario units) and headings; a robot never seen keeps the last ones."""
        p = self.tracker_.predicted(time.time())
        return p[:, :2] * self.unit_, p[:, 2]

    # ------------------------------------------------------------------ sense
    def sense(self, leaders, with_ids):
        self._take(self.link.poll())
        lost, back = self.tracker_.update(self.clock.now())
        events = []
        if lost:
            events.append(LinkLost(agents=[self.row_[r] for r in lost], timeout=self.fleet.timeouts.failure))
        if back:
            events.append(Readmitted(agents=[self.row_[r] for r in back]))
        pos, head = self._estimated()
        known = np.all(np.isfinite(pos), axis=1)
        pos = np.where(known[:, None], pos, self.state_.positions)
        head = np.where(known, head, self.state_.headings)
        self.state_ = AgentState(pos, self.commanded_velocity(head), head)
        measured = self.tracker_.poses  # the poses the latest readings were taken from
        seen = np.all(np.isfinite(measured), axis=1)
        at = (np.where(seen[:, None], measured[:, :2] * self.unit_, pos), np.where(seen, measured[:, 2], head))
        return self.reading(pos, head, self.tracker_.ranges, at=at), events

    def reading(self, positions: np.ndarray, headings: np.ndarray, ranges_m: np.ndarray,
                at: tuple[np.ndarray, np.ndarray] | None = None) -> Reading:
        """The scenario's :class:`~swarmshape.world.Reading` from sonar ranges [m from the rim].

        ``at`` (positions, headings) is where the robots were when the
        ranges were measured (default: ``positions``, ``headings``): each echo
        is placed from that pose, and its range is then taken from the
        current position — a robot that turned since its last sensing
        cycle would otherwise see its old echoes along its new heading.
        """
        count, spacing, offset, rmin, rmax = self.sensor_
        src, src_head = at if at is not None else (positions, headings)
        r = ranges_m[:, :count] * self.unit_ + self.body_radius
        r = np.where((r <= rmax) & np.isfinite(r), np.maximum(r, rmin), np.inf)
        angles = ray_angles(src_head, count, spacing, offset)
        hx = src[:, 0, None] + r * np.cos(angles)
        hy = src[:, 1, None] + r * np.sin(angles)
        pts = np.stack([hx, hy], axis=-1)
        r = np.where(robot_echo(pts, positions, self.body_radius * ROBOT_ECHO_BODIES), np.inf, r)
        fin = np.isfinite(r)
        hits = np.where(fin[..., None], pts, np.nan)
        r = np.where(fin, np.linalg.norm(pts - positions[:, None, :], axis=-1), np.inf)
        return Reading(ranges=r, hit_points=hits, hit_ids=None, angles=angles)

    def state(self) -> AgentState:
        return self.state_

    def commanded_velocity(self, headings: np.ndarray) -> np.ndarray:
        """``(N, 2)`` the velocities the last commands drive (forward speed along each heading).

        What the controller knows of a robot's velocity: differencing
        camera-corrected poses 50 ms apart would turn each centimetre of
        camera noise into tens of cm/s.
        """
        v = 0.5 * (self.wheels_[:, 0] + self.wheels_[:, 1]) * self.wheel_radius_
        return v[:, None] * np.column_stack([np.cos(headings), np.sin(headings)])

    # ------------------------------------------------------------------ act
    def wheel_speeds(self, commands: np.ndarray, command_kind: str) -> np.ndarray:
        """``(N, 2)`` wheel speeds [rad/s] for the strategy's commands (velocity, acceleration or wheels)."""
        st = self.state_
        if command_kind == "wheels":
            ground = np.asarray(commands, dtype=float)
        elif command_kind == "velocity":
            ground = self.drive_.velocity_to_wheels(st.headings, commands)
        elif command_kind == "acceleration":
            u = st.velocities + np.asarray(commands, dtype=float) * self.dt
            ground = self.drive_.velocity_to_wheels(st.headings, u)
        else:
            raise ValueError(f"unknown command kind {command_kind!r}")
        return ground / self.wheel_radius_[:, None]

    def apply(self, commands, command_kind) -> None:
        """Send each robot its wheel speeds, then wait for the next step of ``run.dt``."""
        wheels = self.wheel_speeds(commands, command_kind)
        b = self.fleet.robots[0].body
        self.wheels_ = limit_wheels(wheels, self.wheels_, b.max_wheel_speed, b.max_wheel_accel, self.dt)
        now = time.time()
        self.tracker_.command_sent(self.wheels_, now)
        self.estimates_.command_sent(self.wheels_, now)
        central = self.fleet.central.id
        for k, rid in enumerate(self.ids_):
            self.seq_ += 1
            self.link.send(Command(sender=central, seq=self.seq_, t_sent=now, robot=rid,
                                   wheels=(float(wheels[k, 0]), float(wheels[k, 1]))))
        self.commands_sent_ += len(self.ids_)
        self.pacer_.wait()
        self.pacer_.tick()
        self.step_ += 1
        self.t_ = self.clock.now() - self.t0_  # fleet time: a step that overran took longer than run.dt
        self._take(self.link.poll())
        self._update_truth()
        self.estimates_.log(self.truth_msg_, self.tracker_)

    # ------------------------------------------------------------------ truth
    def _update_truth(self) -> None:
        """The monitors' state after a step: the world process's latest poses, or the estimates."""
        working = self.tracker_.alive.copy()
        m = self.truth_msg_
        if m is not None:
            pos = self.state_.positions.copy()
            head = self.state_.headings.copy()
            for rid, x, y, h in m.poses:
                k = self.row_.get(rid)
                if k is not None:
                    pos[k] = (x * self.unit_, y * self.unit_)
                    head[k] = h
            stopped = [self.row_[r] for r in m.stopped if r in self.row_]
            working[stopped] = False
        else:
            pos, head = self.state_.positions, self.state_.headings
        prev = self.true_prev_ if self.true_prev_ is not None else pos
        self.displacement_ = pos - prev
        self.true_prev_ = pos.copy()
        self.truth_state_ = (pos, self.displacement_ / self.dt, head, working)

    def truth(self) -> Truth:
        pos, vel, head, working = self.truth_state_
        return Truth(self.step_ - 1, self.t_, pos, vel, head, self.displacement_, working, None)

    # ------------------------------------------------------------------ figures
    def summary(self) -> dict:
        """Link statistics and the control loop's timing, for ``summary.json``."""
        link = self.link.stats.summary()
        out = {"fleet": self.fleet.fleet, "fleet_robots": len(self.ids_), "time_scale": self.clock.time_scale,
               "link_messages": link["messages"], "link_lost": link["lost"],
               "link_latency_p50_ms": _finite(link["latency_p50_ms"]),
               "link_latency_p99_ms": _finite(link["latency_p99_ms"]),
               "link_dropped": int(sum(link["dropped"].values())), "commands_sent": self.commands_sent_}
        for kind, n in sorted(link["accepted"].items()):
            out[f"link_accepted_{kind}"] = n
            p50, p99 = self.link.stats.latency_percentiles(kind=kind)
            out[f"link_latency_{kind}_p50_ms"] = _finite(1e3 * p50)
            out[f"link_latency_{kind}_p99_ms"] = _finite(1e3 * p99)
        for reason, n in sorted(link["dropped"].items()):
            out[f"link_dropped_{reason}"] = n
        if self.truth_msg_ is not None:
            out["obstacle_collisions"] = self.truth_msg_.contacts  # counted by the world process
        sent = self.link.sent_summary()
        out["link_injected_loss"] = sent["injected_loss"]
        out.update(self.pacer_.summary("cycle"))
        out.update(self.estimates_.summary())
        return out

    def estimates(self) -> dict[str, np.ndarray] | None:
        """The estimators' poses beside the truth (``estimates.npz``, :class:`~swarmshape.fleet.estimates.EstimateLog`); None without a world's truth."""
        return self.estimates_.arrays()


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


class FleetMonitor(Monitor):
    """Puts a :class:`FleetPlant`'s link and timing figures into ``summary.json``."""

    def __init__(self, plant: FleetPlant):
        self.plant = plant

    def summary(self) -> dict:
        return self.plant.summary()
