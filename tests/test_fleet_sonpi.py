"""SonPI's sensor models: HC-SR04 cones, encoders, odometry and the vision loop (hand-made cases)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmshape.fleet.sonpi import (
    HCSR04,
    Encoder,
    encoder_ticks,
    fuse_pose,
    odometry_step,
    ping_due,
    ray_disc_ranges,
    sonar_ranges,
)

from .helpers import make_world

BODY = 0.08


def _world():
    """A 4 x 2 m box with its walls; a post 1 m ahead of a robot at (1, 1) facing +x."""
    return make_world([{"rectangle": {"min": [2.08, 0.9], "max": [2.3, 1.1]}}], width=4.0, height=2.0)


def test_the_front_sonar_reads_the_nearest_echo_from_the_rim_in_3mm_steps():
    r = sonar_ranges(_world(), np.array([[1.0, 1.0]]), np.zeros(1), HCSR04(), BODY)
    assert r.shape == (1, 5)
    assert r[0, 2] == pytest.approx(1.08 - BODY - 0.0, abs=0.0016)  # the post's face, from the rim
    assert r[0, 2] / 0.003 == pytest.approx(round(r[0, 2] / 0.003))
    assert r[0, 0] == pytest.approx(1.0 - BODY, abs=0.0016) and r[0, 4] == pytest.approx(1.0 - BODY, abs=0.0016)


def test_an_echo_beyond_the_range_is_none_and_one_too_close_reads_the_minimum():
    far = sonar_ranges(_world(), np.array([[1.0, 1.0]]), np.zeros(1), HCSR04(range_max=0.5), BODY)
    assert np.isinf(far[0, 2])
    near = sonar_ranges(_world(), np.array([[1.995, 1.0]]), np.zeros(1), HCSR04(range_min=0.02), BODY)
    assert near[0, 2] == pytest.approx(0.02)


def test_the_cone_sees_a_post_off_its_axis_that_a_single_ray_misses():
    world = make_world([{"circle": {"center": [2.0, 1.1], "radius": 0.03}}], width=4.0, height=2.0)
    pos, head = np.array([[1.0, 1.0]]), np.zeros(1)
    assert np.isfinite(sonar_ranges(world, pos, head, HCSR04(cone_deg=15.0), BODY)[0, 2])  # 5.7° off axis
    assert sonar_ranges(world, pos, head, HCSR04(cone_rays=1), BODY)[0, 2] > 2.0  # the far wall instead


def test_sonars_see_other_robots_but_not_their_own_body():
    pos = np.array([[1.0, 1.0], [1.5, 1.0]])
    r = sonar_ranges(make_world([], width=4.0, height=2.0), pos, np.zeros(2), HCSR04(), BODY)
    assert r[0, 2] == pytest.approx(0.5 - 2 * BODY, abs=0.0016)  # rim to rim
    assert r[1, 2] == pytest.approx(4.0 - 1.5 - BODY, abs=0.0016)  # robot 1 looks past robot 0 at the wall
    own = ray_disc_ranges(pos[:1], np.zeros((1, 1)), pos[:1], BODY, owner=np.array([0]))
    assert np.isinf(own[0, 0])


def test_a_sensor_pings_again_only_after_its_interval():
    due = ping_due(np.array([[0.0, 0.03]]), 0.06, HCSR04(min_interval=0.06))
    assert due.tolist() == [[True, False]]
    assert HCSR04(cone_rays=4).validate() and HCSR04(range_min=5.0).validate() and not HCSR04().validate()


def test_encoders_count_a_revolution_and_drift_with_distance():
    radius = 0.0325
    turn = 2 * math.pi * radius
    assert encoder_ticks(np.array([[turn, -turn]]), radius, Encoder(ticks_per_rev=80, drift_per_m=0.0)).tolist() \
        == [[80, -80]]
    far = encoder_ticks(np.array([[100 * turn, 0.0]]), radius, Encoder(ticks_per_rev=80, drift_per_m=0.01))
    assert far[0, 0] == int(8000 * (1 + 0.01 * 100 * turn))


def test_odometry_of_straight_and_turning_wheels():
    pose = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi / 2]])
    out = odometry_step(pose, np.array([[80, 80], [-40, 40]]), 0.0325, 0.12, 80)
    assert out[0] == pytest.approx([2 * math.pi * 0.0325, 0.0, 0.0])
    assert out[1, :2] == pytest.approx([0.0, 0.0], abs=1e-12)
    turn = math.pi / 2 + 2 * math.pi * 0.0325 / 0.12  # each wheel half a turn, opposite ways
    assert out[1, 2] == pytest.approx(math.atan2(math.sin(turn), math.cos(turn)))


def test_the_vision_loop_bounds_the_encoders_drift():
    radius, axle, ticks = 0.0325, 0.12, 80
    enc = Encoder(ticks_per_rev=ticks, drift_per_m=0.02)
    rng = np.random.default_rng(0)
    travel = np.zeros((1, 2))
    counted = np.zeros((1, 2), dtype=np.int64)
    odo = fused = np.zeros((1, 3))
    for k in range(1, 401):  # 4 m straight along x at 1 cm a step
        travel = travel + 0.01
        now = encoder_ticks(travel, radius, enc)
        odo = odometry_step(odo, now - counted, radius, axle, ticks)
        fused = odometry_step(fused, now - counted, radius, axle, ticks)
        counted = now
        camera = np.array([[0.01 * k, 0.0, 0.0]]) + [[rng.normal(0, 0.005), rng.normal(0, 0.005), 0.0]]
        fused = fuse_pose(fused, camera, np.array([True]), gain=0.2)
    truth = 4.0
    assert odo[0, 0] - truth > 0.1  # the encoders alone overshoot by the drift
    assert abs(fused[0, 0] - truth) < 0.02


def test_fusing_turns_the_heading_the_shorter_way_and_leaves_unseen_robots():
    odo = np.array([[0.0, 0.0, math.pi - 0.1], [1.0, 1.0, 0.0]])
    cam = np.array([[0.0, 0.0, -math.pi + 0.1], [5.0, 5.0, 1.0]])
    out = fuse_pose(odo, cam, np.array([True, False]), gain=0.5)
    assert abs(abs(out[0, 2]) - math.pi) < 1e-9  # through ±π, not back through 0
    assert out[1] == pytest.approx(odo[1])
    with pytest.raises(ValueError, match="gain"):
        fuse_pose(odo, cam, np.array([True, True]), gain=1.5)


def test_the_wheels_never_exceed_their_limits_whatever_is_asked():
    from swarmshape.fleet.sonpi import limit_wheels

    out = limit_wheels(np.array([1e9, -np.inf]), np.zeros(2), 10.0, 40.0, 0.05)
    assert out.tolist() == [2.0, 0.0]  # one step of 40 rad/s² for 50 ms; -inf read as a stop
    w = np.zeros(2)
    for _ in range(100):
        w = limit_wheels(np.array([50.0, np.nan]), w, 10.0, 40.0, 0.05)
    assert w.tolist() == [10.0, 0.0]


def test_the_watchdog_stops_a_robot_that_hears_nothing():
    from swarmshape.fleet.sonpi import WheelGuard

    guard = WheelGuard(max_speed=10.0, max_accel=1000.0, watchdog=0.5)
    guard.command([4.0, 4.0], t=0.0)
    assert guard.step(0.4, 0.05).tolist() == [4.0, 4.0]
    assert guard.step(0.6, 0.05).tolist() == [0.0, 0.0]  # 0.6 s since the last command
    guard.command([-3.0, 3.0], t=0.7)
    assert guard.step(0.75, 0.05).tolist() == [-3.0, 3.0]


def test_hcsr04_readings_quantise_and_limit_the_echoes():
    from swarmshape.fleet.sonpi import HCSR04, hcsr04_readings

    sonar = HCSR04(range_min=0.02, range_max=4.0, resolution=0.003)
    r = hcsr04_readings(np.array([0.0101, 1.0004, 3.9999, 4.2, np.inf]), sonar)
    assert r[0] == 0.02 and abs(r[1] - 0.999) < 1e-12 and abs(r[2] - 3.999) < 1e-9
    assert np.isinf(r[3]) and np.isinf(r[4])


def test_diff_drive_step_drives_straight_turns_in_place_and_arcs():
    from swarmshape.fleet.sonpi import diff_drive_step

    p = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    w = np.array([[0.2, 0.2], [-0.06, 0.06], [0.1, 0.3]])
    out = diff_drive_step(p, w, axle=0.12, dt=1.0)
    assert np.allclose(out[0], [0.2, 0.0, 0.0])
    assert np.allclose(out[1, :2], [1.0, 1.0]) and np.isclose(out[1, 2], 1.0)
    # an arc of radius v / omega = 0.2 / (0.2 / 0.12) = 0.12 through 1/0.6 rad... ends on the circle
    v, om = 0.2, 0.2 / 0.12
    centre = np.array([0.0, v / om])
    assert np.isclose(np.linalg.norm(out[2, :2] - centre), v / om)
    assert np.isclose(out[2, 2], np.angle(np.exp(1j * om)))


def test_the_watchdog_stops_the_wheels_at_once():
    from swarmshape.fleet.sonpi import WheelGuard

    guard = WheelGuard(max_speed=10.0, max_accel=20.0, watchdog=0.5)
    guard.command([8.0, 8.0], t=0.0)
    for k in range(10):
        guard.step(0.05 * k, 0.05)
    assert guard.wheels_.tolist() == [8.0, 8.0] and not guard.tripped  # the step 0.45-0.5 s is driven
    assert guard.step(0.5, 0.05).tolist() == [0.0, 0.0] and guard.tripped  # none past 0.5 s; no ramp down
