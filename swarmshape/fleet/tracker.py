"""What the central controller knows of each robot: its pose estimate, its latest readings, alive or not.

:class:`RobotTracker` turns the messages a central controller accepts into
the arrays an Observation needs:

* a robot's pose is dead-reckoned from its encoder ticks
  (:func:`~swarmshape.fleet.sonpi.odometry_step`) and pulled toward every
  camera pose of it (:func:`~swarmshape.fleet.sonpi.fuse_pose`, the vision
  loop); it is unknown (``nan``) until the camera has seen the robot once;
* between measurements the pose is predicted with the wheel speeds the
  controller commanded since the measurement (:meth:`RobotTracker.predicted`):
  a robot turning at 3 rad/s turns 0.75 rad in one 250 ms sensing cycle, so
  a controller steering from the last measured heading would steer late;
  a camera frame is compared with the pose predicted for the frame's own
  time, and the fused correction moves the measured pose;
* its latest sonar ranges are kept with their measurement time;
* a robot silent (no accepted message) for longer than ``timeout`` is
  declared failed, and one heard again is re-admitted: :meth:`RobotTracker.update`
  reports both transitions so the controller can raise its events.
"""

from __future__ import annotations

import math

import numpy as np

from .messages import CameraPoses, Sensing
from .sonpi import diff_drive_step, fuse_pose, odometry_step

__all__ = ["RobotTracker"]

#: Commands kept for the prediction (6.4 s at the 20 Hz control step): older than any measurement in use.
COMMAND_HISTORY = 128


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
    time_scale
        Fleet seconds per second of the messages' timestamps (the fleet clock's).
    odometry
        Whether encoder ticks move the pose; False with ``gain=1`` is the
        camera alone (each frame's pose, predicted on by the commands since).

    Notes
    -----
    Timestamps (``t_measured``, ``t_frame``, :meth:`command_sent`'s and
    :meth:`predicted`'s) are the senders' wall clocks, which must agree (one
    machine, or robots synchronised by NTP/PTP).
    """

    def __init__(self, robots, *, sonars: int = 5, wheel_radius: float = 0.0325, axle: float = 0.12,
                 ticks_per_rev: int = 80, timeout: float = 1.0, gain: float = 0.3, time_scale: float = 1.0,
                 odometry: bool = True):
        self.robots = [int(r) for r in robots]
        self.sonars = sonars
        self.wheel_radius = wheel_radius
        self.axle = axle
        self.ticks_per_rev = ticks_per_rev
        self.timeout = timeout
        self.gain = gain
        self.time_scale = time_scale
        self.odometry = odometry
        n = len(self.robots)
        self.row_ = {r: k for k, r in enumerate(self.robots)}
        self.pose_ = np.full((n, 3), np.nan)
        self.ranges_ = np.full((n, sonars), np.inf)
        self.measured_ = np.full(n, -math.inf)
        self.t_pose_ = np.full(n, -math.inf)  # the time pose_ is of
        self.cmd_t_ = np.full(COMMAND_HISTORY, -math.inf)  # ring buffer of commands: send times ...
        self.cmd_w_ = np.zeros((COMMAND_HISTORY, n, 2))  # ... and ground wheel speeds [m/s]
        self.cmd_k_ = 0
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
        if self.odometry and self.has_ticks_[k] and np.all(np.isfinite(self.pose_[k])):
            d = (ticks - self.ticks_[k])[None]
            self.pose_[k] = odometry_step(self.pose_[k][None], d, self.wheel_radius, self.axle,
                                          self.ticks_per_rev)[0]
            self.t_pose_[k] = m.t_measured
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
        self.t_pose_[rows[first]] = m.t_frame
        if len(again):
            # the vision loop's correction, judged at the frame's time, moves the measured pose
            at_frame = self._advance(again, np.full(len(again), m.t_frame))
            fused = fuse_pose(at_frame, cam[~first], np.ones(len(again), bool), self.gain)
            if not self.odometry:  # no ticks move the pose: it is the fused pose at the frame's time
                self.pose_[again], self.t_pose_[again] = fused, m.t_frame
                return
            delta = fused - at_frame
            delta[:, 2] = np.angle(np.exp(1j * delta[:, 2]))
            corrected = self.pose_[again] + delta
            corrected[:, 2] = np.angle(np.exp(1j * corrected[:, 2]))
            self.pose_[again] = corrected

    def command_sent(self, wheels: np.ndarray, t: float) -> None:
        """The wheel speeds ``(N, 2)`` [rad/s] commanded to every robot at ``t``, for :meth:`predicted`."""
        k = self.cmd_k_ % COMMAND_HISTORY
        self.cmd_t_[k] = float(t)
        self.cmd_w_[k] = np.asarray(wheels, dtype=float) * self.wheel_radius
        self.cmd_k_ += 1

    def _advance(self, rows: np.ndarray, t_to: np.ndarray) -> np.ndarray:
        """Poses of ``rows`` driven from their ``t_pose_`` to ``t_to`` by the commands in force meanwhile.

        Each command holds from its send time to the next one's; a loop
        over the kept commands (not over robots), vectorised over robots.
        """
        order = np.argsort(self.cmd_t_)
        starts = self.cmd_t_[order]
        ends = np.append(starts[1:], np.inf)
        pose = self.pose_[rows].copy()
        t_from = self.t_pose_[rows]
        for h in np.flatnonzero(np.isfinite(starts) & (ends > t_from.min()) & (starts < t_to.max())):
            span = np.minimum(ends[h], t_to) - np.maximum(starts[h], t_from)
            dt = np.maximum(span, 0.0) * self.time_scale
            pose = diff_drive_step(pose, self.cmd_w_[order[h]][rows], self.axle, dt)
        return pose

    def predicted(self, t: float) -> np.ndarray:
        """``(N, 3)`` pose estimates at ``t``: the measured ones driven on by the commands since (``nan``: unseen)."""
        rows = np.flatnonzero(np.all(np.isfinite(self.pose_), axis=1) & np.isfinite(self.t_pose_))
        out = self.pose_.copy()
        if len(rows):
            out[rows] = self._advance(rows, np.full(len(rows), float(t)))
        return out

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
