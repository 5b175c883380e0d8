"""``swarmshape fleet check``: a pre-flight of every robot before a mission.

The central controller's side of the fleet (its key, its link) asks each
robot, in three phases:

1. **answers** — for ``listen`` seconds it collects what each robot sends:
   a robot heard is alive; one that sends only heartbeats has sonars that
   never completed a reading;
2. **sensors** — every sonar reading of the listen window is a distance in
   the HC-SR04's range or ``inf`` (no echo); a ``nan`` or a value outside
   the range fails; all five silent is a warning (open space, or echo pins
   not wired);
3. **motors** — every robot turns in place, left wheel back and right wheel
   forward, then the other way round (each motor in both directions), at
   ``spin_speed`` for ``spin_time`` seconds each. Its encoders must count
   each wheel the commanded way, within :data:`TICK_TOLERANCE` of the ticks
   the command implies; with a camera, the robot must be seen and turn the
   commanded way by about the angle the wheels imply. It ends facing where
   it began, wheels stopped.

Each robot gets one :class:`RobotCheck`; the command prints one line per
robot and exits 0 when every robot is ready, 1 when any is not.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .messages import CameraPoses, Command, Sensing
from .sonpi import HCSR04

__all__ = ["RobotCheck", "PreFlight", "judge_sonars", "judge_wheel", "judge_turn", "expected_ticks",
           "expected_turn", "TICK_TOLERANCE"]

#: Measured ticks (and camera turn) may differ from the command's by this fraction: wheels accelerate, commands
#: take a network trip and the last command is held until the watchdog; a count outside is a motor or encoder
#: that does not follow its command (wrong gain, a slipping gear, an encoder on the other wheel).
TICK_TOLERANCE = 0.5
#: Command period during the spin [s] (the robot's loop period: well inside its watchdog).
COMMAND_PERIOD = 0.05
#: Largest turn a spin may command [rad]: the camera's heading change is read the shorter way round.
MAX_TURN = 0.8 * math.pi
#: Seconds waited after a spin for the sensing cycle that carries its last ticks (two 250 ms cycles).
SETTLE = 0.6


@dataclass
class RobotCheck:
    """One robot's pre-flight: each part's verdict and what it saw."""

    robot: int
    answers: bool = False
    messages: int = 0
    sensing: int = 0
    sonars: str = "no readings"
    sonars_ok: bool = False
    motors: str = "not run"
    motors_ok: bool = False
    camera: str = "no camera"
    camera_ok: bool = True
    warnings: list[str] = field(default_factory=list)

    @property
    def ready(self) -> bool:
        return self.answers and self.sonars_ok and self.motors_ok and self.camera_ok

    def line(self) -> str:
        """One line: the verdict, then each part."""
        verdict = "ready" if self.ready else "NOT READY"
        head = f"robot {self.robot}: {verdict}"
        if not self.answers:
            return f"{head}: did not answer"
        parts = [f"{self.messages} messages", f"sonars {self.sonars}", f"motors {self.motors}",
                 f"camera {self.camera}", *self.warnings]
        return f"{head}: " + "; ".join(parts)


def judge_sonars(readings: np.ndarray, sonar: HCSR04) -> tuple[bool, str, list[str]]:
    """Verdict on ``(K, S)`` readings [m] of one robot: every value in range or ``inf``; the last set, and warnings."""
    r = np.asarray(readings, dtype=float)
    if r.size == 0:
        return False, "no readings (heartbeats only: a sonar never completed a ping)", []
    finite = np.isfinite(r)
    bad = np.isnan(r) | (finite & ((r < 0.0) | (r > sonar.range_max + sonar.resolution)))
    last = " ".join("-" if not math.isfinite(v) else f"{v:.2f}" for v in r[-1])
    warn = []
    if not finite.any():
        warn.append("no sonar heard an echo (open space within range, or echo lines not wired)")
    if bad.any():
        cols = sorted({int(c) for c in np.flatnonzero(bad.any(axis=0))})
        return False, f"out of range on sonar(s) {cols} (last: {last} m)", warn
    return True, f"ok ({r.shape[1]} read; last: {last} m)", warn


def expected_ticks(spin_speed: float, spin_time: float, ticks_per_rev: int) -> float:
    """Ticks a wheel at ``spin_speed`` [rad/s] counts in ``spin_time`` [s]."""
    return spin_speed * spin_time / (2.0 * math.pi) * ticks_per_rev


def expected_turn(spin_speed: float, spin_time: float, wheel_radius: float, axle: float) -> float:
    """Heading change [rad] of a spin in place with the wheels at ∓``spin_speed`` for ``spin_time``."""
    return 2.0 * spin_speed * wheel_radius * spin_time / axle


def judge_wheel(counted: float, expected: float) -> bool:
    """Whether a wheel counted ``counted`` ticks where the command implies ``expected`` (signed)."""
    return expected != 0 and counted * expected > 0 and abs(counted / expected - 1.0) <= TICK_TOLERANCE


def judge_turn(turned: float, expected: float) -> bool:
    """Whether the camera's heading change [rad] follows the commanded turn (sign, and size within tolerance)."""
    return turned * expected > 0 and abs(turned / expected - 1.0) <= TICK_TOLERANCE


def _readings(sets: list[tuple[float, ...]]) -> np.ndarray:
    """``(K, S)`` readings from ``K`` sensing messages (sets shorter than the longest padded with ``nan``)."""
    if not sets:
        return np.empty((0, 0))
    width = max(len(r) for r in sets)
    out = np.full((len(sets), width), np.nan)
    for k, r in enumerate(sets):
        out[k, : len(r)] = r
    return out


class PreFlight:
    """Answers, sensors and motors of every robot of a fleet, through the central controller's link.

    Parameters
    ----------
    fleet
        The validated fleet file.
    link
        A central-role :class:`~swarmshape.fleet.transport.FleetLink`.
    listen
        Seconds to collect messages before the spin [s], once every robot
        has sent readings or ``start_timeout`` has passed.
    start_timeout
        Seconds to wait for every robot's first readings [s].
    spin_speed, spin_time
        Each wheel's speed [rad/s] and each spin's duration [s].
    motors
        Spin the robots (False: answers and sensors only, for robots on a bench with no room to turn).
    camera
        Require the camera to see every robot and its turns (default: when the fleet file has a camera).
    sonar
        The sonars' model (its range bounds a sane reading).
    """

    def __init__(self, fleet, *, link, listen: float = 1.5, start_timeout: float = 5.0, spin_speed: float = 3.0,
                 spin_time: float = 1.0, motors: bool = True, camera: bool | None = None,
                 sonar: HCSR04 | None = None):
        self.fleet = fleet
        self.link = link
        self.listen = listen
        self.start_timeout = start_timeout
        self.spin_speed = spin_speed
        self.spin_time = spin_time
        self.motors = motors
        self.camera = (fleet.camera is not None) if camera is None else camera
        self.sonar = sonar if sonar is not None else HCSR04()
        self.check_spin()
        self.ids_ = [r.id for r in fleet.robots]
        self.checks_ = {r: RobotCheck(r) for r in self.ids_}
        self.readings_: dict[int, list[tuple[float, ...]]] = {r: [] for r in self.ids_}
        self.ticks_: dict[int, tuple[float, tuple[int, int]]] = {}
        self.heading_: dict[int, float] = {}
        self.seq_ = 0

    def check_spin(self) -> None:
        """``ValueError`` naming the option when the spin exceeds a robot's wheel limit or :data:`MAX_TURN`."""
        if not 0.0 < self.listen <= 60.0:
            raise ValueError(f"--listen: must be in (0, 60] seconds, got {self.listen}")
        if not 0.0 < self.start_timeout <= 3600.0:
            raise ValueError(f"--start-timeout: must be in (0, 3600] seconds, got {self.start_timeout}")
        if not 0.0 < self.spin_time <= 5.0:
            raise ValueError(f"--spin-time: must be in (0, 5] seconds, got {self.spin_time}")
        for r in self.fleet.robots:
            b = r.body
            if not 0.0 < self.spin_speed <= b.max_wheel_speed:
                raise ValueError(f"--spin-speed: must be in (0, {b.max_wheel_speed:g}] rad/s (robot {r.id}'s "
                                 f"max_wheel_speed), got {self.spin_speed}")
            turn = expected_turn(self.spin_speed, self.spin_time, b.wheel_radius, b.axle)
            if turn > MAX_TURN:
                raise ValueError(f"--spin-time: robot {r.id} would turn {math.degrees(turn):.0f}° per spin, more "
                                 f"than {math.degrees(MAX_TURN):.0f}°; use a shorter spin or a lower --spin-speed")

    # ------------------------------------------------------------------ messages
    def take(self) -> None:
        """Every accepted message: robots heard, their readings and ticks, the camera's headings."""
        for m in self.link.poll():
            if isinstance(m, CameraPoses):
                for rid, _, _, h in m.poses:
                    if rid in self.checks_:
                        self.heading_[rid] = float(h)
                continue
            c = self.checks_.get(m.sender)
            if c is None:
                continue
            c.answers = True
            c.messages += 1
            if isinstance(m, Sensing):
                c.sensing += 1
                self.readings_[m.sender].append(tuple(m.ranges))
                self.ticks_[m.sender] = (m.t_measured, tuple(m.ticks))

    def wait_for_readings(self) -> None:
        """Take messages until every robot has sent readings (and the camera has seen it), or ``start_timeout``."""
        end = time.monotonic() + self.start_timeout
        while time.monotonic() < end:
            self.take()
            if all(r in self.ticks_ and (not self.camera or r in self.heading_) for r in self.ids_):
                return
            time.sleep(COMMAND_PERIOD)

    def wait(self, seconds: float) -> None:
        """Take messages for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.take()
            time.sleep(COMMAND_PERIOD)
        self.take()

    def drive(self, wheels: dict[int, tuple[float, float]], seconds: float) -> None:
        """Command ``wheels`` [rad/s] to each robot every :data:`COMMAND_PERIOD` for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            now = time.time()
            for rid, w in wheels.items():
                self.seq_ += 1
                self.link.send(Command(sender=self.fleet.central.id, seq=self.seq_, t_sent=now, robot=rid,
                                       wheels=(float(w[0]), float(w[1]))))
            self.take()
            time.sleep(COMMAND_PERIOD)

    # ------------------------------------------------------------------ phases
    def run(self) -> list[RobotCheck]:
        """The three phases; one :class:`RobotCheck` per robot, in the fleet file's order."""
        self.wait_for_readings()
        self.wait(self.listen)
        for rid, c in self.checks_.items():
            c.sonars_ok, c.sonars, c.warnings = judge_sonars(_readings(self.readings_[rid]), self.sonar)
        ready = [r for r, c in self.checks_.items() if c.answers and r in self.ticks_]
        if self.motors and ready:
            self.spin_all(ready)
        elif not self.motors:
            for c in self.checks_.values():
                c.motors, c.motors_ok = "not run (--no-motors)", True
        if self.camera:
            for rid, c in self.checks_.items():
                if c.camera == "no camera":
                    seen = rid in self.heading_
                    c.camera, c.camera_ok = ("seen" if seen else "not seen"), seen
        return [self.checks_[r] for r in self.ids_]

    def spin_all(self, robots: list[int]) -> None:
        """Turn every robot in ``robots`` one way then back, judging its encoders (and the camera's heading)."""
        w = self.spin_speed
        turns = []
        for sign in (1.0, -1.0):  # counter-clockwise (left back, right forward), then back
            before = {r: self.ticks_[r][1] for r in robots}
            head0 = dict(self.heading_)
            t_stop = time.time() + self.spin_time
            self.drive({r: (-sign * w, sign * w) for r in robots}, self.spin_time)
            self.drive({r: (0.0, 0.0) for r in robots}, SETTLE)  # stopped; the last ticks arrive
            after = {r: self.ticks_[r][1] for r in robots if self.ticks_[r][0] >= t_stop}
            turns.append((sign, before, after, head0, dict(self.heading_)))
        for rid in robots:
            self._judge_spins(rid, turns)

    def _judge_spins(self, rid: int, turns) -> None:
        body = self.fleet.robot(rid).body
        n = expected_ticks(self.spin_speed, self.spin_time, body.ticks_per_rev)
        angle = expected_turn(self.spin_speed, self.spin_time, body.wheel_radius, body.axle)
        c = self.checks_[rid]
        ok, texts, cam_ok, cam_texts = True, [], True, []
        for sign, before, after, head0, head1 in turns:
            if rid not in after:
                ok = False
                texts.append("no ticks after the spin")
                continue
            dl, dr = (after[rid][k] - before[rid][k] for k in (0, 1))
            good = judge_wheel(dl, -sign * n) and judge_wheel(dr, sign * n)
            ok &= good
            texts.append(f"left {dl:+d} right {dr:+d}")
            if self.camera and rid in head0 and rid in head1:
                turned = math.remainder(head1[rid] - head0[rid], 2 * math.pi)
                cam_ok &= judge_turn(turned, sign * angle)
                cam_texts.append(f"{math.degrees(turned):+.0f}°")
            elif self.camera:
                cam_ok = False
                cam_texts.append("not seen")
        c.motors_ok = ok
        c.motors = f"{'ok' if ok else 'FAILED'} ({', then '.join(texts)} ticks; expected ∓{n:.0f})"
        if self.camera:
            c.camera_ok = cam_ok
            c.camera = (f"{'ok' if cam_ok else 'FAILED'} (turned {' then '.join(cam_texts)}; "
                        f"expected ±{math.degrees(angle):.0f}°)")
