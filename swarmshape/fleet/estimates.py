"""The vision loop measured: encoders alone, camera alone and the fused estimate against the truth.

On a simulated fleet the world process publishes every robot's true pose
(:class:`~swarmshape.fleet.messages.WorldTruth`). :class:`EstimateLog`
keeps two shadow :class:`~swarmshape.fleet.tracker.RobotTracker`\\ s beside
the central controller's own, fed the same accepted messages and commands:

* ``encoders``: the first camera sight, then odometry only (gain 0);
* ``camera``: each camera frame's pose, ticks ignored (gain 1, no odometry);
* ``fused``: the controller's tracker (odometry pulled toward every frame by
  the fleet's gain), the estimate the strategy steers by.

All three are predicted to the truth message's send time with the commands
in force (:meth:`~swarmshape.fleet.tracker.RobotTracker.predicted`), so a
pose is judged at the instant the truth is of. Only the central
controller's view changes nothing: the shadows never steer.
"""

from __future__ import annotations

import numpy as np

from .messages import CameraPoses, WorldTruth
from .tracker import RobotTracker

__all__ = ["EstimateLog", "pose_errors", "ESTIMATORS"]

#: The estimators compared, in table order.
ESTIMATORS = ("encoders", "camera", "fused")
#: Centimetres per metre (the errors are reported in cm, whatever the scenario's units).
CM = 100.0


def pose_errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error [m] and absolute heading error [rad] of poses ``(N, 3)`` against the truth ``(N, 3)``."""
    e, t = np.asarray(estimate, dtype=float), np.asarray(truth, dtype=float)
    pos = np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])
    head = np.abs(np.angle(np.exp(1j * (e[:, 2] - t[:, 2]))))
    return pos, head


class EstimateLog:
    """The three estimators' poses and errors against the world's truth, step by step.

    Parameters
    ----------
    robots
        Robot ids (row ``k`` is ``robots[k]``).
    record_every
        Poses are kept every this many logged steps (the run's
        ``record_every``); the errors of every step count in :meth:`summary`.
    **tracker
        The fleet's tracker parameters (sonars, drive, timeout,
        time_scale); the shadows take their own ``gain`` and ``odometry``.
    """

    def __init__(self, robots, *, record_every: int = 1, **tracker):
        self.robots = [int(r) for r in robots]
        self.record_every = int(record_every)
        kw = {k: v for k, v in tracker.items() if k not in ("gain", "odometry")}
        self.shadows_ = {"encoders": RobotTracker(self.robots, gain=0.0, **kw),
                         "camera": RobotTracker(self.robots, gain=1.0, odometry=False, **kw)}
        self.row_ = {r: k for k, r in enumerate(self.robots)}
        self.last_t_ = -np.inf
        self.logged_ = 0
        self.camera_frames_ = 0
        self.camera_missing_ = 0
        self.errors_: dict[str, list[np.ndarray]] = {name: [] for name in ESTIMATORS}
        self.headings_: dict[str, list[np.ndarray]] = {name: [] for name in ESTIMATORS}
        self.frames_: dict[str, list[np.ndarray]] = {name: [] for name in ("t", "truth", *ESTIMATORS)}

    def on_message(self, message, t: float) -> None:
        """An accepted message (not the truth), as the controller's tracker takes it; camera frames are counted."""
        if isinstance(message, CameraPoses):
            self.camera_frames_ += 1
            self.camera_missing_ += len(self.robots) - len({r for r, *_ in message.poses} & self.row_.keys())
        for tr in self.shadows_.values():
            tr.on_message(message, t)

    def command_sent(self, wheels: np.ndarray, t: float) -> None:
        """The wheel speeds commanded at ``t`` (for the shadows' predictions)."""
        for tr in self.shadows_.values():
            tr.command_sent(wheels, t)

    def truth_poses(self, m: WorldTruth) -> np.ndarray:
        """``(N, 3)`` true poses [m, m, rad] from a truth message (``nan`` for robots it lacks)."""
        out = np.full((len(self.robots), 3), np.nan)
        for rid, x, y, h in m.poses:
            k = self.row_.get(rid)
            if k is not None:
                out[k] = (x, y, h)
        return out

    def log(self, m: WorldTruth | None, fused: RobotTracker) -> None:
        """Judge every estimator against a truth message not logged before (a repeated one is skipped)."""
        if m is None or m.t_world <= self.last_t_:
            return
        self.last_t_ = m.t_world
        truth = self.truth_poses(m)
        poses = {"fused": fused.predicted(m.t_sent),
                 **{name: tr.predicted(m.t_sent) for name, tr in self.shadows_.items()}}
        if not all(np.all(np.isfinite(p)) for p in poses.values()) or not np.all(np.isfinite(truth)):
            return  # a robot not yet seen has no estimate to judge
        for name in ESTIMATORS:
            pos, head = pose_errors(poses[name], truth)
            self.errors_[name].append(pos)
            self.headings_[name].append(head)
        if self.logged_ % self.record_every == 0:
            self.frames_["t"].append(np.array(m.t_world))
            self.frames_["truth"].append(truth)
            for name in ESTIMATORS:
                self.frames_[name].append(poses[name])
        self.logged_ += 1

    def summary(self) -> dict:
        """Per estimator: mean, p95 and max position error [cm] and p95 heading error [deg] over robots and steps.

        Also the camera frames accepted and the robot-frames they lacked
        (a robot the localiser lost or could not see), with or without a truth.
        """
        out: dict = {"camera_frames": self.camera_frames_, "camera_robot_frames_missing": self.camera_missing_}
        for name in ESTIMATORS:
            if not self.errors_[name]:
                continue
            pos = np.concatenate(self.errors_[name]) * CM
            head = np.degrees(np.concatenate(self.headings_[name]))
            out[f"estimate_error_{name}_mean_cm"] = float(pos.mean())
            out[f"estimate_error_{name}_p95_cm"] = float(np.percentile(pos, 95))
            out[f"estimate_error_{name}_max_cm"] = float(pos.max())
            out[f"estimate_heading_error_{name}_p95_deg"] = float(np.percentile(head, 95))
        return out

    def arrays(self) -> dict[str, np.ndarray] | None:
        """``estimates.npz``: ``t`` ``(F,)`` [s], ``truth`` and each estimator's poses ``(F, N, 3)`` [m, m, rad]; None if nothing was logged."""
        if not self.frames_["t"]:
            return None
        out = {k: np.stack(v) for k, v in self.frames_.items()}
        out["robots"] = np.asarray(self.robots)
        return out
