"""The vision loop measured: encoders alone, camera alone and the fused estimate against the truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmshape.fleet import CameraPoses, Sensing
from swarmshape.fleet.estimates import EstimateLog, pose_errors
from swarmshape.fleet.messages import WorldTruth
from swarmshape.fleet.tracker import RobotTracker

R, AXLE, TICKS = 0.0325, 0.12, 80
REV = 2 * math.pi * R
DRIVE = {"wheel_radius": R, "axle": AXLE, "ticks_per_rev": TICKS}


def _sensing(seq, ticks, t):
    return Sensing(sender=1, seq=seq, t_sent=t, ranges=(1.0,) * 5, ticks=ticks, t_measured=t)


def _camera(t, x, y=0.0, h=0.0):
    return CameraPoses(sender=900, seq=0, t_sent=t, t_frame=t, poses=((1, x, y, h),))


def _truth(t, x, y=0.0, h=0.0):
    return WorldTruth(sender=901, seq=0, t_sent=t, t_world=t, poses=((1, x, y, h),))


def test_pose_errors_are_distances_and_the_shorter_way_round():
    pos, head = pose_errors(np.array([[3.0, 4.0, math.pi - 0.1]]), np.array([[0.0, 0.0, -math.pi + 0.1]]))
    assert pos[0] == pytest.approx(5.0)
    assert head[0] == pytest.approx(0.2)


def test_the_camera_alone_takes_each_frame_and_ignores_the_ticks():
    tr = RobotTracker([1], gain=1.0, odometry=False, **DRIVE)
    tr.on_message(_camera(0.0, 0.0), 0.0)
    tr.on_message(_sensing(1, (0, 0), 0.1), 0.1)
    tr.on_message(_sensing(2, (80, 80), 0.2), 0.2)  # one revolution: ignored
    assert tr.poses[0] == pytest.approx([0.0, 0.0, 0.0])
    tr.on_message(_camera(0.3, 0.25), 0.3)
    assert tr.poses[0] == pytest.approx([0.25, 0.0, 0.0])


def test_each_estimator_is_judged_against_the_truth():
    """Encoders that under-count (slip), a camera 1 cm off: the log sees each one's own error."""
    fused = RobotTracker([1], gain=0.5, **DRIVE)
    log = EstimateLog([1], **DRIVE)
    msgs = [(_camera(0.0, 0.0), 0.0), (_sensing(1, (0, 0), 0.05), 0.05),
            (_sensing(2, (80, 80), 0.25), 0.25),  # the ticks say one revolution ...
            (_camera(0.3, 1.2 * REV + 0.01), 0.3)]  # ... the ground went 1.2 revolutions; the camera is 1 cm ahead
    for m, t in msgs:
        fused.on_message(m, t)
        log.on_message(m, t)
    log.log(_truth(0.3, 1.2 * REV), fused)
    s = log.summary()
    assert s["estimate_error_encoders_mean_cm"] == pytest.approx(100 * 0.2 * REV, rel=1e-6)
    assert s["estimate_error_camera_mean_cm"] == pytest.approx(1.0, rel=1e-6)
    # fused: halfway from the encoders' pose toward the camera's
    assert s["estimate_error_fused_mean_cm"] == pytest.approx(100 * abs(0.5 * (0.2 * REV + 0.01) - 0.2 * REV),
                                                              rel=1e-6)
    assert s["camera_frames"] == 2 and s["camera_robot_frames_missing"] == 0
    log.log(_truth(0.3, 1.2 * REV), fused)  # the same truth again: not counted twice
    a = log.arrays()
    assert a["truth"].shape == (1, 1, 3) and a["fused"].shape == (1, 1, 3)
    assert a["robots"].tolist() == [1]


def test_a_robot_not_yet_seen_is_not_judged_and_a_frame_without_it_counts_missing():
    fused = RobotTracker([1, 2], **DRIVE)
    log = EstimateLog([1, 2], **DRIVE)
    m = _camera(0.0, 0.0)  # robot 2 not in the frame
    fused.on_message(m, 0.0)
    log.on_message(m, 0.0)
    log.log(WorldTruth(sender=901, seq=0, t_sent=0.0, t_world=0.0, poses=((1, 0.0, 0.0, 0.0), (2, 1.0, 0.0, 0.0))),
            fused)
    s = log.summary()
    assert "estimate_error_fused_mean_cm" not in s
    assert s["camera_robot_frames_missing"] == 1
    assert log.arrays() is None
