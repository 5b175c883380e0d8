"""What the central controller knows of each robot: its pose estimate, its latest readings, alive or not.

:class:`RobotTracker` turns the messages a central controller accepts into
the arrays an Observation needs:

* a robot's pose is dead-reckoned from its encoder ticks
  (:func:`~swarmshape.fleet.sonpi.odometry_step`) and pulled toward every
  camera pose of it (:func:`~swarmshape.fleet.sonpi.fuse_pose`, the vision
  loop); it is unknown (``nan``) until the camera has seen the robot once;
* its latest sonar ranges are kept with their measurement time;
* a robot silent (no accepted message) for longer than ``timeout`` is
  declared failed, and one heard again is re-admitted: :meth:`RobotTracker.update`
  reports both transitions so the controller can raise its events.
"""

from __future__ import annotations

import math

import numpy as np

from .messages import CameraPoses, Sensing
from .sonpi import fuse_pose, odometry_step

__all__ = ["RobotTracker"]


class RobotTracker:
    """Pose estimates, readings and liveness of a fleet's robots.

    Parameters
    ----------
    robots
        Robot ids; row ``k`` of every array is ``robots[k]``.
    sonars
        Readings per robot.
    wheel_radius, axle, ticks_per_rev
        The drive (fleet file ``body``) for the odometry.
    timeout
        A robot silent this long is failed [s] (fleet file ``timeouts.failure``).
    gain
        The vision loop's gain per camera frame (0: encoders only, 1: camera only).
    """

    def __init__(self, robots, *, sonars: int = 5, wheel_radius: float = 0.0325, axle: float = 0.12,
                 ticks_per_rev: int = 80, timeout: float = 1.0, gain: float = 0.3):
        self.robots = [int(r) for r in robots]
        self.sonars = sonars
        self.wheel_radius = wheel_radius
        self.axle = axle
        self.ticks_per_rev = ticks_per_rev
        self.timeout = timeout
        self.gain = gain
        n = len(self.robots)
        self.row_ = {r: k for k, r in enumerate(self.robots)}
        self.pose_ = np.full((n, 3), np.nan)
        self.ranges_ = np.full((n, sonars), np.inf)
        self.measured_ = np.full(n, -math.inf)
        self.ticks_ = np.zeros((n, 2), dtype=np.int64)
        self.has_ticks_ = np.zeros(n, dtype=bool)
        self.heard_ = np.full(n, -math.inf)
        self.alive_ = np.zeros(n, dtype=bool)

    def on_message(self, message, t: float) -> None:
        """Take one accepted message (any kind) received at ``t`` [s]; others' robots are ignored."""
        if isinstance(message, CameraPoses):
            self._camera(message)
            return
        k = self.row_.get(message.sender)
        if k is None:
            return
        self.heard_[k] = max(self.heard_[k], float(t))
        if isinstance(message, Sensing):
            self._sensing(k, message)

    def _sensing(self, k: int, m: Sensing) -> None:
        if m.t_measured < self.measured_[k]:
            return  # an older reading than the one held
        r = np.full(self.sonars, np.inf)
        r[: min(self.sonars, len(m.ranges))] = m.ranges[: self.sonars]
        self.ranges_[k], self.measured_[k] = r, m.t_measured
        ticks = np.asarray(m.ticks, dtype=np.int64)
        if self.has_ticks_[k] and np.all(np.isfinite(self.pose_[k])):
            d = (ticks - self.ticks_[k])[None]
            self.pose_[k] = odometry_step(self.pose_[k][None], d, self.wheel_radius, self.axle,
                                          self.ticks_per_rev)[0]
        self.ticks_[k], self.has_ticks_[k] = ticks, True

    def _camera(self, m: CameraPoses) -> None:
        known = [(self.row_[r], (x, y, h)) for r, x, y, h in m.poses if r in self.row_]
        if not known:
            return
        rows = np.array([k for k, _ in known])
        cam = np.array([p for _, p in known], dtype=float)
        first = ~np.all(np.isfinite(self.pose_[rows]), axis=1)
        self.pose_[rows[first]] = cam[first]  # first sight: the camera's pose as it is
        again = rows[~first]
        if len(again):
            self.pose_[again] = fuse_pose(self.pose_[again], cam[~first], np.ones(len(again), bool), self.gain)

    def update(self, t: float) -> tuple[list[int], list[int]]:
        """Liveness at ``t`` [s]: the robots newly declared failed and the ones re-admitted (ids)."""
        alive = float(t) - self.heard_ <= self.timeout
        lost = [self.robots[k] for k in np.flatnonzero(self.alive_ & ~alive)]
        back = [self.robots[k] for k in np.flatnonzero(~self.alive_ & alive)]
        self.alive_ = alive
        return lost, back

    @property
    def poses(self) -> np.ndarray:
        """``(N, 3)`` pose estimates (x, y, heading); ``nan`` until the camera has seen the robot."""
        return self.pose_.copy()

    @property
    def ranges(self) -> np.ndarray:
        """``(N, sonars)`` latest readings [m] (``inf``: no echo, or nothing heard)."""
        return self.ranges_.copy()

    @property
    def alive(self) -> np.ndarray:
        """``(N,)`` bool: heard within the timeout at the last :meth:`update`."""
        return self.alive_.copy()
