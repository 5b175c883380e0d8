"""The world process of a simulated fleet: the true state, the robots' bodies, their sonars' echoes, the camera.

``swarmshape fleet world`` owns what no robot and no controller may know:
the obstacles (moving ones too) and every robot's true pose. Each step of
``run.dt`` it

1. takes the wheel speeds each robot's process drives (:class:`~swarmshape.fleet.messages.Wheels`);
   a robot heard from for longer than the fleet's failure timeout is
   ``stopped`` (its process is gone and its motors with it);
2. moves each body by its wheels with wheel-slip noise
   (:func:`~swarmshape.fleet.sonpi.diff_drive_step`; the encoders count the
   wheels, not the ground, so slip is what odometry cannot see), stopped
   where it touches an obstacle (:func:`~swarmshape.world.resolve_motion`),
   then moves the moving obstacles;
3. sends each robot the nearest echo in each of its sonars' cones
   (:func:`~swarmshape.fleet.sonpi.sonar_echoes`; obstacles and other
   robots' bodies reflect), which its HC-SR04 model reads;
4. plays the overhead camera at its own rate, signed with the camera's key
   (:class:`~swarmshape.fleet.messages.CameraPoses`): noisy poses of every
   robot, or (``camera="synthetic"``) the poses the real localiser reads
   from a frame rendered of the true poses;
5. publishes the true poses for the central controller's monitors
   (:class:`~swarmshape.fleet.messages.WorldTruth`).

Wire messages are in metres and radians; the world works in the scenario's
units (``units: cm`` scales every length by 100).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..start import start_positions
from ..world import World, ray_angles, resolve_motion
from .clock import FleetClock, Pacer
from .messages import CameraPoses, Echoes, Wheels, WorldTruth
from .sonpi import HCSR04, diff_drive_step, sonar_echoes

__all__ = ["FleetWorld", "start_poses", "sonar_mounts", "CAMERA_MODES"]

#: How the world plays the overhead camera: Gaussian noise on the truth, or rendered frames read by the localiser.
CAMERA_MODES = ("noise", "synthetic")


def sonar_mounts(scenario) -> np.ndarray:
    """``(S,)`` mount angles of the scenario's range sensors relative to the heading [rad]."""
    se = scenario.sensors
    return ray_angles(np.zeros(1), se.count, se.spacing, se.offset)[0]


def start_poses(scenario, world: World, seed: int) -> np.ndarray:
    """``(N, 3)`` start poses of a mission with ``seed``: the simulator's placement for that seed.

    The same child generator as :meth:`~swarmshape.runtime.Mission.reset`
    places the robots, so a simulated fleet starts where ``swarmshape run``
    with the same seed does, facing the first target from the swarm's centre.
    """
    rng_start = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(4)[0])
    pos = start_positions(scenario, world, rng_start)
    target = np.asarray(scenario.targets, dtype=float)[0]
    heading = math.atan2(*(target - pos.mean(axis=0))[::-1])
    return np.column_stack([pos, np.full(len(pos), heading)])


class FleetWorld:
    """The true state of a simulated fleet, stepped on the fleet clock.

    Parameters
    ----------
    scenario
        Validated scenario (arena, obstacles, start, ``run.dt``); its
        ``swarm.count`` must equal the fleet's robots.
    fleet
        Validated fleet file (robots' bodies, camera, world id, timeouts).
    keys
        Every sender's key by id (:meth:`~swarmshape.fleet.config.FleetFile.keys`).
    link
        This process's :class:`~swarmshape.fleet.transport.FleetLink` (sender: the world's id).
    clock
        The fleet clock.
    seed
        Mission seed: the start placement, slip and camera noise.
    sonar
        The sonars' model (metres): its cone and range bound the echoes.
    camera
        ``"noise"``: the camera's poses are the truth plus the fleet file's
        Gaussian noise; ``"synthetic"``: frames rendered from the truth and
        read by the real localiser (:class:`~swarmshape.fleet.camera.SyntheticCamera`,
        OpenCV), with its errors and lost robots.
    """

    def __init__(self, scenario, fleet, keys, *, link, clock: FleetClock, seed: int = 0, sonar: HCSR04 | None = None,
                 camera: str = "noise"):
        if camera not in CAMERA_MODES:
            raise ValueError(f"--camera: expected one of {', '.join(CAMERA_MODES)}, got {camera!r}")
        if scenario.swarm.count != len(fleet.robots):
            raise ValueError(f"robots: the fleet has {len(fleet.robots)} robots, the scenario "
                             f"{scenario.name!r} {scenario.swarm.count} agents")
        if fleet.world is None or fleet.camera is None:
            raise ValueError("world: a simulated fleet needs world and camera entries (id and key)")
        self.scenario = scenario
        self.fleet = fleet
        self.keys = keys
        self.link = link
        self.clock = clock
        self.seed = seed
        self.sonar = sonar if sonar is not None else HCSR04()
        u = scenario.units_per_metre
        self.unit_ = u
        self.ids_ = [r.id for r in fleet.robots]
        self.row_ = {r: k for k, r in enumerate(self.ids_)}
        body = np.array([[r.body.wheel_radius, r.body.axle, r.body.slip] for r in fleet.robots])
        self.wheel_radius_ = body[:, 0] * u
        self.axle_ = float(np.mean(body[:, 1])) * u
        self.slip_ = body[:, 2]
        self.body_radius_ = float(scenario.swarm.body_radius)
        self.dt_ = float(scenario.run.dt)
        step_travel = float(scenario.swarm.max_speed) * self.dt_
        self.world_ = World(scenario, reach=max(self.sonar.range_max * u, step_travel + self.body_radius_))
        self.poses_ = start_poses(scenario, self.world_, seed)
        self.mounts_ = sonar_mounts(scenario)
        sn = self.sonar  # its cone in the scenario's units, for the echoes
        self.cone_ = HCSR04(range_min=sn.range_min * u, range_max=sn.range_max * u, cone_deg=sn.cone_deg,
                            cone_rays=sn.cone_rays)
        n = len(self.ids_)
        self.wheels_ = np.zeros((n, 2))
        self.heard_ = np.full(n, -math.inf)
        self.ever_heard_ = np.zeros(n, dtype=bool)
        rng_slip, rng_camera = (np.random.default_rng(s) for s in np.random.SeedSequence([int(seed), 7]).spawn(2))
        self.rng_slip_ = rng_slip
        self.rng_camera_ = rng_camera
        self.camera_every_ = max(1, round(1.0 / (fleet.camera.rate * self.dt_)))
        self.camera_key_ = keys[fleet.camera.id]
        self.camera = camera
        self.synthetic_ = self._synthetic_camera(rng_camera) if camera == "synthetic" else None
        self.steps_ = 0
        self.seq_: dict = {}
        self.contacts_ = 0

    # ------------------------------------------------------------------ pieces
    def take_wheels(self, messages, t: float) -> None:
        """Each robot's latest driven wheel speeds [rad/s] from its :class:`Wheels` messages."""
        for m in messages:
            if isinstance(m, Wheels) and m.sender in self.row_:
                k = self.row_[m.sender]
                self.wheels_[k] = m.wheels
                self.heard_[k] = t
                self.ever_heard_[k] = True

    def stopped(self, t: float) -> np.ndarray:
        """``(N,)`` bool: robots whose process drove its wheels once and has been silent past the failure timeout."""
        return self.ever_heard_ & (t - self.heard_ > self.fleet.timeouts.failure)

    def move_bodies(self, t: float) -> None:
        """Eq. of a differential drive with slip, the no-tunnelling resolver, then the moving obstacles."""
        wheels = np.where(self.stopped(t)[:, None] | ~self.ever_heard_[:, None], 0.0, self.wheels_)
        slip = 1.0 + self.slip_[:, None] * self.rng_slip_.standard_normal(wheels.shape)
        ground = wheels * self.wheel_radius_[:, None] * slip
        moved = diff_drive_step(self.poses_, ground, self.axle_, self.dt_)
        pos, _ = resolve_motion(self.world_, self.poses_[:, :2], moved[:, :2], self.body_radius_, self.dt_)
        self.poses_ = np.column_stack([pos, moved[:, 2]])
        self.world_.step(self.dt_)
        self.contacts_ += int(self.world_.overlap(pos, self.body_radius_, static=False).sum())

    def echoes(self) -> np.ndarray:
        """``(N, S)`` nearest echo in each sonar cone from each robot's rim [m] (``inf``: none)."""
        d = sonar_echoes(self.world_, self.poses_[:, :2], self.poses_[:, 2], self.cone_, self.body_radius_,
                         self.mounts_)
        return d / self.unit_

    def camera_poses(self) -> tuple[tuple[int, float, float, float], ...]:
        """Every robot's pose as the camera sees it [m, m, rad]: the truth plus Gaussian noise."""
        cam = self.fleet.camera
        n = len(self.ids_)
        xy = self.poses_[:, :2] / self.unit_ + cam.position_noise * self.rng_camera_.standard_normal((n, 2))
        h = np.angle(np.exp(1j * (self.poses_[:, 2] + cam.heading_noise * self.rng_camera_.standard_normal(n))))
        return tuple((rid, float(xy[k, 0]), float(xy[k, 1]), float(h[k])) for k, rid in enumerate(self.ids_))

    def _synthetic_camera(self, rng: np.random.Generator):
        """The rendered camera over this arena (metres), the fleet file's markers and localiser settings."""
        from .camera import SyntheticCamera

        a, cam, u = self.scenario.arena, self.fleet.camera, self.unit_
        return SyntheticCamera(self.ids_, (float(a.width) / u, float(a.height) / u), marker_side=cam.marker_side,
                               body_radius=self.body_radius_ / u, corner_inset=cam.corner_inset,
                               detect_every=cam.detect_every, lost_after=cam.lost_after, rng=rng)

    def located_poses(self) -> tuple[tuple[int, float, float, float], ...]:
        """The robots the synthetic camera's localiser finds in a frame of the true poses [m, m, rad]."""
        p = self.poses_
        true = {rid: (float(p[k, 0] / self.unit_), float(p[k, 1] / self.unit_), float(p[k, 2]))
                for k, rid in enumerate(self.ids_)}
        found, _ = self.synthetic_.locate(true)
        return tuple((rid, *found[rid]) for rid in sorted(found))

    def camera_report(self) -> dict:
        """The synthetic camera's localiser figures (frames, detected, tracked, lost); empty for the noise model."""
        return self.synthetic_.report() if self.synthetic_ is not None else {}

    def _next_seq(self, stream) -> int:
        """The next sequence number of one stream (each receiver sees its own stream without gaps)."""
        self.seq_[stream] = self.seq_.get(stream, 0) + 1
        return self.seq_[stream]

    def publish(self, t: float) -> None:
        """Echoes to every robot, the camera's frame when due, the truth for the monitors."""
        now = time.time()
        wid = self.fleet.world.id
        for k, d in enumerate(self.echoes()):
            self.link.send(Echoes(sender=wid, seq=self._next_seq(k), t_sent=now, robot=self.ids_[k],
                                  distances=tuple(float(v) for v in d), t_world=t))
        if self.steps_ % self.camera_every_ == 0:
            poses = self.camera_poses() if self.synthetic_ is None else self.located_poses()
            cam = CameraPoses(sender=self.fleet.camera.id, seq=self._next_seq("camera"), t_sent=time.time(),
                              t_frame=now, poses=poses)
            self.link.send(cam, key=self.camera_key_)
        true = tuple((rid, float(self.poses_[k, 0] / self.unit_), float(self.poses_[k, 1] / self.unit_),
                      float(self.poses_[k, 2])) for k, rid in enumerate(self.ids_))
        stopped = tuple(self.ids_[k] for k in np.flatnonzero(self.stopped(t)))
        self.link.send(WorldTruth(sender=wid, seq=self._next_seq("truth"), t_sent=now, t_world=t, poses=true,
                                  stopped=stopped, contacts=self.contacts_))

    # ------------------------------------------------------------------ loop
    def step(self) -> None:
        """One world step of ``run.dt``."""
        t = self.clock.now()
        self.take_wheels(self.link.poll(), t)
        self.move_bodies(t)
        self.steps_ += 1
        self.publish(t)

    def run(self, keep_going: Callable[[], bool]) -> dict:
        """Step until ``keep_going()`` is false; the loop's timing figures."""
        pacer = Pacer(self.clock, self.dt_)
        while keep_going():
            pacer.tick()
            self.step()
            pacer.wait()
        return pacer.summary("world")
