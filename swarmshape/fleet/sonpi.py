"""SonPI's sensors as pure array functions: HC-SR04 sonars, quadrature encoders, odometry, the vision loop.

Chapter 7's robots carry five HC-SR04 sonars 45° apart, wheel encoders, and
are seen by an overhead camera whose positions correct the encoders' drift
(Sec. 7.3.1, "the vision loop"). These functions model them for a simulated
robot and estimate its pose the way the central controller will:

* :func:`sonar_ranges` — each sonar's reading: the nearest echo inside its
  beam cone (obstacles and other robots' bodies alike, :func:`sonar_echoes`),
  none beyond the range, quantised to the sensor's resolution
  (:func:`hcsr04_readings`); :func:`ping_due` spaces a sensor's pings.
* :func:`diff_drive_step` — a differential-drive body's motion for its
  ground wheel speeds.
* :func:`encoder_ticks` — the ticks each wheel's quadrature encoder counts
  for the wheel's rotation, with a slow multiplicative drift (tyre wear,
  wheel-radius error).
* :func:`odometry_step` — dead reckoning from tick increments (differential
  drive).
* :func:`fuse_pose` — the vision loop as a complementary filter: the
  encoder estimate pulled toward the camera's pose by a gain per update.
* :func:`limit_wheels` and :class:`WheelGuard` — what a robot drives
  whatever it is sent: wheel speed and acceleration limits, and a watchdog
  that stops it when no valid command arrived for a while.

All are vectorised over robots (``(N, ...)`` arrays), with no state of their
own; :class:`HCSR04` and :class:`Encoder` hold the sensors' parameters.
"""

from __future__ import annotations

import math

import numpy as np

from ..registry import Parameters
from ..world.sensing import cast_rays

__all__ = ["HCSR04", "Encoder", "SONAR_MOUNTS", "sonar_echoes", "hcsr04_readings", "sonar_ranges",
           "diff_drive_step", "ray_disc_ranges", "ping_due",
           "encoder_ticks", "odometry_step", "fuse_pose", "limit_wheels", "WheelGuard"]

#: SonPI's five sonars, 45° apart across the front half-plane [rad from the heading].
SONAR_MOUNTS = np.deg2rad([-90.0, -45.0, 0.0, 45.0, 90.0])


class HCSR04(Parameters):
    """An HC-SR04 ultrasonic ranger.

    Parameters
    ----------
    range_min, range_max
        Closest and farthest echo it reports [m] (datasheet: 2–400 cm); no
        echo beyond ``range_max`` reads ``inf``, one under ``range_min``
        reads ``range_min``.
    cone_deg
        Full beam angle [°] (about 15°); the nearest echo inside it is the reading.
    cone_rays
        Rays that sample the cone (odd: the axis is one of them).
    resolution
        Reading step [m] (about 3 mm).
    min_interval
        Shortest time between two pings of one sensor [s] (60 ms: echoes of
        the last ping have died away).
    noise_std
        Gaussian noise on each reading [m].
    """

    def __init__(self, *, range_min: float = 0.02, range_max: float = 4.0, cone_deg: float = 15.0,
                 cone_rays: int = 5, resolution: float = 0.003, min_interval: float = 0.06,
                 noise_std: float = 0.0):
        self.range_min = range_min
        self.range_max = range_max
        self.cone_deg = cone_deg
        self.cone_rays = cone_rays
        self.resolution = resolution
        self.min_interval = min_interval
        self.noise_std = noise_std

    def validate(self) -> list[str]:
        problems = []
        if not 0 <= self.range_min < self.range_max:
            problems.append(f"range_min: must be >= 0 and below range_max ({self.range_max}), got {self.range_min}")
        if not 0 < self.cone_deg < 180:
            problems.append(f"cone_deg: must be in (0, 180), got {self.cone_deg}")
        if isinstance(self.cone_rays, bool) or not isinstance(self.cone_rays, int) or self.cone_rays < 1 \
                or self.cone_rays % 2 == 0:
            problems.append(f"cone_rays: must be an odd integer >= 1, got {self.cone_rays!r}")
        for name in ("resolution", "min_interval", "noise_std"):
            if getattr(self, name) < 0:
                problems.append(f"{name}: must be >= 0, got {getattr(self, name)}")
        return problems


class Encoder(Parameters):
    """A quadrature wheel encoder.

    Parameters
    ----------
    ticks_per_rev
        Counts per wheel revolution (quadrature: four per slot).
    drift_per_m
        Fractional scale error gained per metre travelled (tyre wear and a
        wheel radius that is not quite the nominal one): a wheel that has
        rolled ``s`` m counts ``(1 + drift_per_m · s)`` times its true rotation.
    """

    def __init__(self, *, ticks_per_rev: int = 80, drift_per_m: float = 0.002):
        self.ticks_per_rev = ticks_per_rev
        self.drift_per_m = drift_per_m

    def validate(self) -> list[str]:
        if isinstance(self.ticks_per_rev, bool) or not isinstance(self.ticks_per_rev, int) \
                or self.ticks_per_rev < 1:
            return [f"ticks_per_rev: must be an integer >= 1, got {self.ticks_per_rev!r}"]
        return []


def ray_disc_ranges(origins: np.ndarray, angles: np.ndarray, centres: np.ndarray, radius: float,
                    owner: np.ndarray | None = None) -> np.ndarray:
    """``(N, m)`` distance along each ray to the nearest disc of ``radius`` at ``centres`` (``inf``: none).

    ``owner[i]`` is the disc ray row ``i`` starts on (it does not see its
    own body); discs containing the origin are skipped too.
    """
    o = np.asarray(origins, dtype=float)[:, None, None, :]  # (N, 1, 1, 2)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, :, None, :]  # (N, m, 1, 2)
    c = np.asarray(centres, dtype=float)[None, None, :, :]  # (1, 1, K, 2)
    w = o - c
    b = np.sum(w * d, axis=-1)
    cc = np.sum(w * w, axis=-1) - radius * radius
    disc = b * b - cc
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc >= 0) & (t >= 0) & (cc > 0)
    if owner is not None:
        hit &= np.arange(len(centres))[None, None, :] != np.asarray(owner)[:, None, None]
    return np.where(hit, t, np.inf).min(axis=2, initial=np.inf)


def sonar_echoes(world, positions: np.ndarray, headings: np.ndarray, sonar: HCSR04, body_radius: float,
                 mounts: np.ndarray = SONAR_MOUNTS, reach: float | None = None) -> np.ndarray:
    """Distances ``(N, S)`` from each robot's rim to the nearest echo in each sonar's cone (``inf``: none).

    The physics of the sonars, before the sensor: each cone is sampled by
    ``cone_rays`` rays from the robot's centre, and the world's obstacles and
    every other robot's body (a disc of ``body_radius``) reflect. ``reach``
    bounds the rays (default: the sensor's ``range_max``).
    """
    x = np.asarray(positions, dtype=float)
    n, s = len(x), len(mounts)
    half = 0.5 * math.radians(sonar.cone_deg)
    spread = np.linspace(-half, half, sonar.cone_rays) if sonar.cone_rays > 1 else np.zeros(1)
    ang = (np.asarray(headings, dtype=float)[:, None, None] + np.asarray(mounts)[None, :, None]
           + spread[None, None, :]).reshape(n, s * len(spread))
    reach = (sonar.range_max if reach is None else reach) + body_radius
    walls, _ = cast_rays(world, x, ang, reach, with_ids=False)
    bodies = ray_disc_ranges(x, ang, x, body_radius, owner=np.arange(n))
    return np.minimum(walls, bodies).reshape(n, s, len(spread)).min(axis=2) - body_radius


def hcsr04_readings(echoes: np.ndarray, sonar: HCSR04, rng: np.random.Generator | None = None) -> np.ndarray:
    """What HC-SR04s read ``(…, S)`` [m] for echo distances ``echoes``: noise, resolution, range limits.

    No echo within ``range_max`` reads ``inf``; one nearer than ``range_min``
    reads ``range_min``.
    """
    r = np.asarray(echoes, dtype=float)
    if rng is not None and sonar.noise_std > 0:
        r = r + sonar.noise_std * rng.standard_normal(r.shape)
    if sonar.resolution > 0:
        r = np.round(r / sonar.resolution) * sonar.resolution
    r = np.maximum(r, sonar.range_min)
    return np.where(r <= sonar.range_max, r, np.inf)


def sonar_ranges(world, positions: np.ndarray, headings: np.ndarray, sonar: HCSR04,
                 body_radius: float, mounts: np.ndarray = SONAR_MOUNTS,
                 rng: np.random.Generator | None = None) -> np.ndarray:
    """Readings ``(N, S)`` [m] of each robot's sonars (``inf``: no echo).

    :func:`sonar_echoes` (the nearest echo in each cone, from the robot's
    rim) read by :func:`hcsr04_readings` (noise, resolution, range limits).
    """
    return hcsr04_readings(sonar_echoes(world, positions, headings, sonar, body_radius, mounts), sonar, rng)


def diff_drive_step(poses: np.ndarray, wheel_speeds: np.ndarray, axle: float, dt: float) -> np.ndarray:
    """Poses ``(N, 3)`` after driving ground wheel speeds ``(N, 2)`` (left, right) [length/s] for ``dt``.

    Exact integration of a constant ``(v, ω)`` arc: ``v = (v_l + v_r) / 2``,
    ``ω = (v_r - v_l) / axle``.
    """
    p = np.asarray(poses, dtype=float)
    w = np.asarray(wheel_speeds, dtype=float)
    v = 0.5 * (w[:, 0] + w[:, 1])
    om = (w[:, 1] - w[:, 0]) / axle
    th0 = p[:, 2]
    th1 = th0 + om * dt
    small = np.abs(om) < 1e-9
    safe = np.where(small, 1.0, om)
    out = p.copy()
    out[:, 0] += np.where(small, v * np.cos(th0) * dt, v / safe * (np.sin(th1) - np.sin(th0)))
    out[:, 1] += np.where(small, v * np.sin(th0) * dt, -v / safe * (np.cos(th1) - np.cos(th0)))
    out[:, 2] = np.angle(np.exp(1j * th1))
    return out


def ping_due(last_ping: np.ndarray, t: float, sonar: HCSR04) -> np.ndarray:
    """``(N, S)`` bool: sensors whose last ping is at least ``min_interval`` old at time ``t`` [s]."""
    return float(t) - np.asarray(last_ping, dtype=float) >= sonar.min_interval - 1e-12


def encoder_ticks(wheel_travel: np.ndarray, wheel_radius: float, encoder: Encoder) -> np.ndarray:
    """``(N, 2)`` cumulative ticks counted for each wheel's cumulative travel ``wheel_travel`` [m].

    The count is ``floor(rotation · ticks_per_rev · (1 + drift_per_m · |travel|))``
    (toward zero for reverse travel): the drift grows with the distance rolled.
    """
    s = np.asarray(wheel_travel, dtype=float)
    turns = s / (2.0 * math.pi * wheel_radius)
    scaled = turns * encoder.ticks_per_rev * (1.0 + encoder.drift_per_m * np.abs(s))
    return np.trunc(scaled).astype(np.int64)


def odometry_step(pose: np.ndarray, dticks: np.ndarray, wheel_radius: float, axle: float,
                  ticks_per_rev: int) -> np.ndarray:
    """Poses ``(N, 3)`` (x, y, heading) after the wheels counted ``dticks`` ``(N, 2)`` (left, right).

    Differential-drive dead reckoning with the arc's midpoint heading:
    ``ds = (s_l + s_r) / 2``, ``dθ = (s_r - s_l) / axle``.
    """
    p = np.asarray(pose, dtype=float)
    s = np.asarray(dticks, dtype=float) * (2.0 * math.pi * wheel_radius / ticks_per_rev)
    ds = 0.5 * (s[:, 0] + s[:, 1])
    dth = (s[:, 1] - s[:, 0]) / axle
    mid = p[:, 2] + 0.5 * dth
    out = p.copy()
    out[:, 0] += ds * np.cos(mid)
    out[:, 1] += ds * np.sin(mid)
    out[:, 2] = np.angle(np.exp(1j * (p[:, 2] + dth)))
    return out


def fuse_pose(odometry: np.ndarray, camera: np.ndarray, seen: np.ndarray, gain: float) -> np.ndarray:
    """The vision loop: poses ``(N, 3)`` with the encoder estimate pulled toward the camera's by ``gain``.

    A complementary filter: ``x ← x + gain (x_cam − x)`` for each robot the
    camera saw (``seen``), the heading along the shorter way round; the
    others keep their odometry. ``gain`` 1 takes the camera's pose, 0
    ignores it; between, the camera's noise is averaged while the encoders'
    drift is corrected.
    """
    if not 0.0 <= gain <= 1.0:
        raise ValueError(f"gain must be in [0, 1], got {gain}")
    out = np.asarray(odometry, dtype=float).copy()
    cam = np.asarray(camera, dtype=float)
    k = np.asarray(seen, dtype=bool)
    out[k, :2] += gain * (cam[k, :2] - out[k, :2])
    dth = np.angle(np.exp(1j * (cam[k, 2] - out[k, 2])))
    out[k, 2] = np.angle(np.exp(1j * (out[k, 2] + gain * dth)))
    return out


def limit_wheels(target: np.ndarray, current: np.ndarray, max_speed: float, max_accel: float,
                 dt: float) -> np.ndarray:
    """Wheel speeds ``(..., 2)`` [rad/s] one step of ``dt`` toward ``target``, within the wheels' limits.

    Non-finite targets are read as 0 (stop); the result never exceeds
    ``max_speed`` and changes by at most ``max_accel · dt`` per step,
    whatever was asked.
    """
    tgt = np.where(np.isfinite(target), target, 0.0)
    tgt = np.clip(tgt, -max_speed, max_speed)
    step = max_accel * dt
    return np.clip(np.asarray(current, dtype=float) + np.clip(tgt - current, -step, step), -max_speed, max_speed)


class WheelGuard:
    """A robot's last line of defence: wheel limits and the command watchdog.

    Parameters
    ----------
    max_speed, max_accel
        Wheel limits [rad/s, rad/s²].
    watchdog
        A robot that has heard no valid command for this long stops [s].
    """

    def __init__(self, *, max_speed: float, max_accel: float, watchdog: float = 0.5):
        self.max_speed = max_speed
        self.max_accel = max_accel
        self.watchdog = watchdog
        self.target_ = np.zeros(2)
        self.wheels_ = np.zeros(2)
        self.heard_ = -math.inf
        self.tripped_ = True

    def command(self, wheels, t: float) -> None:
        """A valid command arrived at ``t`` [s] (it was authenticated and in sequence)."""
        self.target_ = np.asarray(wheels, dtype=float).reshape(2)
        self.heard_ = float(t)

    @property
    def tripped(self) -> bool:
        """Whether the watchdog held the wheels at the last :meth:`step`."""
        return self.tripped_

    def step(self, t: float, dt: float) -> np.ndarray:
        """The wheel speeds to drive for the next ``dt``: toward the command within the limits, or 0.

        A stale command (the step would end more than ``watchdog`` after the
        last valid one) stops the wheels at once — the motors are switched off and brake — rather
        than ramping down at ``max_accel``: a robot whose controller is gone
        must not coast on.
        """
        # the wheels never turn past ``watchdog`` seconds after the last valid command:
        # a step that would end beyond it is not driven
        self.tripped_ = float(t) + float(dt) - self.heard_ > self.watchdog + 1e-9
        if self.tripped_:
            self.wheels_ = np.zeros(2)
        else:
            self.wheels_ = limit_wheels(self.target_, self.wheels_, self.max_speed, self.max_accel, dt)
        return self.wheels_
