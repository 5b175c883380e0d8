"""The central controller's view of its robots: poses from encoders and the camera, readings, liveness."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmshape.fleet import CameraPoses, Heartbeat, Sensing
from swarmshape.fleet.tracker import RobotTracker

R, AXLE, TICKS = 0.0325, 0.12, 80
REV = 2 * math.pi * R  # metres per wheel revolution


def _sensing(robot, seq, ticks, t, ranges=(1.0, 2.0, 3.0, 4.0, 5.0)):
    return Sensing(sender=robot, seq=seq, t_sent=t, ranges=ranges, ticks=ticks, t_measured=t)


def _camera(t, *poses):
    return CameraPoses(sender=900, seq=0, t_sent=t, t_frame=t, poses=tuple(poses))


def test_a_pose_is_unknown_until_the_camera_sees_the_robot_then_dead_reckoned():
    tr = RobotTracker([1, 2], wheel_radius=R, axle=AXLE, ticks_per_rev=TICKS, gain=0.5)
    tr.on_message(_sensing(1, 0, (0, 0), 0.0), 0.0)
    assert np.isnan(tr.poses[0]).all()
    tr.on_message(_camera(0.1, (1, 1.0, 2.0, 0.0)), 0.1)
    assert tr.poses[0] == pytest.approx([1.0, 2.0, 0.0])
    tr.on_message(_sensing(1, 1, (80, 80), 0.2), 0.2)  # one revolution of both wheels: straight ahead
    assert tr.poses[0] == pytest.approx([1.0 + REV, 2.0, 0.0])
    tr.on_message(_camera(0.3, (1, 1.0 + REV + 0.1, 2.0, 0.0)), 0.3)  # the camera sees it 10 cm farther
    assert tr.poses[0, 0] == pytest.approx(1.0 + REV + 0.05)  # halfway, gain 0.5
    assert np.isnan(tr.poses[1]).all()


def test_readings_keep_the_newest_measurement():
    tr = RobotTracker([1])
    tr.on_message(_sensing(1, 1, (0, 0), 2.0, ranges=(0.5, math.inf, 1.0, 1.0, 1.0)), 2.0)
    tr.on_message(_sensing(1, 0, (0, 0), 1.0, ranges=(9.0,) * 5), 2.1)  # measured earlier, arrived later
    assert tr.ranges[0].tolist() == [0.5, math.inf, 1.0, 1.0, 1.0]


def test_a_silent_robot_is_declared_failed_and_readmitted_when_heard_again():
    tr = RobotTracker([1, 2], timeout=1.0)
    for t in (0.0, 0.5):
        tr.on_message(Heartbeat(sender=1, seq=int(2 * t), t_sent=t), t)
        tr.on_message(Heartbeat(sender=2, seq=int(2 * t), t_sent=t), t)
    assert tr.update(0.6) == ([], [1, 2])  # both heard: admitted
    tr.on_message(Heartbeat(sender=1, seq=2, t_sent=1.2), 1.2)
    assert tr.update(1.7) == ([2], [])  # robot 2 silent for 1.2 s
    assert tr.alive.tolist() == [True, False]
    tr.on_message(Heartbeat(sender=2, seq=3, t_sent=1.8), 1.8)
    assert tr.update(1.9) == ([], [2])
    tr.on_message(Heartbeat(sender=7, seq=0, t_sent=2.0), 2.0)  # not in the fleet: ignored
    assert tr.update(2.0) == ([], [])


def test_a_plant_declared_failure_shrinks_the_ellipse_region_and_a_readmission_grows_it():
    """Eq. 4.47 follows a robot the fleet lost, and the area comes back when it is re-admitted."""
    import dataclasses

    from swarmshape.runtime import Mission
    from swarmshape.scenarios import load_scenario
    from swarmshape.sim import make_strategy

    sc = load_scenario("ch4-six", ["run.max_time=2"])
    strategy = make_strategy(sc, "ellipse")
    mission = Mission.from_scenario(sc, strategy)
    obs = mission.reset(0)
    strategy.plan(obs)
    full = strategy.area
    alive = obs.alive.copy()
    alive[[1, 4]] = False
    strategy.notice_failures(np.array([1, 4]))
    strategy.plan(dataclasses.replace(obs, alive=alive))
    assert strategy.area == pytest.approx(full * 4 / 6)
    strategy.notice_recoveries(np.array([1, 4]))
    strategy.plan(obs)
    assert strategy.area == pytest.approx(full)


def test_an_ellipse_region_with_every_member_lost_keeps_planning():
    """Eq. 4.47 with no member left keeps one agent's area (a region of zero area has no axes)."""
    import dataclasses

    from swarmshape.runtime import Mission
    from swarmshape.scenarios import load_scenario
    from swarmshape.sim import make_strategy

    sc = load_scenario("ch4-six", ["run.max_time=2"])
    strategy = make_strategy(sc, "ellipse")
    obs = Mission.from_scenario(sc, strategy).reset(0)
    strategy.plan(obs)
    full = strategy.area
    strategy.notice_failures(np.arange(6))
    strategy.plan(dataclasses.replace(obs, alive=np.zeros(6, dtype=bool)))
    assert strategy.area == pytest.approx(full / 6)


def test_between_measurements_the_pose_is_driven_on_by_the_commands_sent():
    tr = RobotTracker([1], wheel_radius=R, axle=AXLE, ticks_per_rev=TICKS, gain=0.5)
    tr.on_message(_camera(1.0, (1, 0.0, 0.0, 0.0)), 1.0)
    spin = 1.0 / R  # rad/s of a wheel rolling 1 m/s
    tr.command_sent(np.array([[spin, spin]]), 1.0)  # 1 m/s straight ahead for 0.5 s ...
    tr.command_sent(np.array([[-spin * 0.5 * AXLE, spin * 0.5 * AXLE]]), 1.5)  # ... then turning 1 rad/s in place
    assert tr.predicted(1.5)[0] == pytest.approx([0.5, 0.0, 0.0])
    assert tr.predicted(2.0)[0] == pytest.approx([0.5, 0.0, 0.5])
    assert tr.poses[0] == pytest.approx([0.0, 0.0, 0.0])  # the measured pose itself is unchanged
    # a camera frame of t = 1.5 is compared with the pose predicted for 1.5, not with the frame-1.0 pose:
    # 10 cm farther than predicted, so half of that (gain 0.5) corrects the measured pose
    tr.on_message(_camera(1.5, (1, 0.6, 0.0, 0.0)), 1.6)
    assert tr.poses[0] == pytest.approx([0.05, 0.0, 0.0])
    assert tr.predicted(2.0)[0] == pytest.approx([0.55, 0.0, 0.5])


def test_a_faster_fleet_clock_drives_the_prediction_faster():
    tr = RobotTracker([1], wheel_radius=R, axle=AXLE, ticks_per_rev=TICKS, time_scale=2.0)
    tr.on_message(_camera(0.0, (1, 0.0, 0.0, 0.0)), 0.0)
    tr.command_sent(np.array([[1.0 / R, 1.0 / R]]), 0.0)
    assert tr.predicted(0.25)[0] == pytest.approx([0.5, 0.0, 0.0])
