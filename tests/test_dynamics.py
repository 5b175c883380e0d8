import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmshape.world import (
    AgentState,
    DoubleIntegrator,
    SingleIntegrator,
    Unicycle,
    resolve_motion,
)
from swarmshape.world.geometry import ray_segment_distance, swept_contact_fraction

from .helpers import make_world

THIN = [{"rectangle": {"min": [9.95, 2], "max": [10.05, 18]}}, {"circle": {"center": [15, 15], "radius": 1}}]
vec = st.tuples(st.floats(-50, 50), st.floats(-50, 50))


def state(n, pos=None):
    pos = np.zeros((n, 2)) if pos is None else pos
    return AgentState(pos, np.zeros((n, 2)), np.zeros(n))


@settings(max_examples=60, deadline=None)
@given(cmds=st.lists(vec, min_size=1, max_size=20), vmax=st.floats(0.1, 5), amax=st.floats(0.1, 10))
def test_speed_limits(cmds, vmax, amax):
    c = np.array(cmds, dtype=float)
    n = len(c)
    for model in (SingleIntegrator(max_speed=vmax), DoubleIntegrator(max_speed=vmax, max_accel=amax)):
        for kind in ("velocity", "acceleration"):
            s = model.intend(state(n), c, kind, 0.05)
            assert np.all(np.linalg.norm(s.velocities, axis=1) <= vmax + 1e-9)
    uni = Unicycle(max_speed=vmax, wheel_base=0.2)
    s = uni.intend(state(n), c, "velocity", 0.05)
    assert np.all(np.linalg.norm(s.velocities, axis=1) <= vmax + 1e-9)
    s = uni.intend(state(n), c, "wheels", 0.05)
    assert np.all(np.linalg.norm(s.velocities, axis=1) <= vmax + 1e-9)


def test_double_integrator_accel_limit():
    m = DoubleIntegrator(max_speed=10, max_accel=2)
    s = m.intend(state(1), np.array([[100.0, 0]]), "acceleration", 0.1)
    assert s.velocities[0, 0] == pytest.approx(0.2)


def test_unicycle_arc_is_exact():
    m = Unicycle(max_speed=1.0, wheel_base=0.5)
    s = state(1)
    wheels = np.array([[0.5, 1.0]])  # v = 0.75, omega = 1 rad/s
    for _ in range(int(round(2 * np.pi / 0.01))):
        s = m.intend(s, wheels, "wheels", 0.01)
    # a full circle of radius v / omega returns to the start
    assert np.linalg.norm(s.positions[0]) < 1e-2


def test_unicycle_turns_toward_command():
    m = Unicycle(max_speed=1.0, wheel_base=0.2, max_turn_rate=2.0)
    s = state(1)
    for _ in range(200):
        s = m.intend(s, np.array([[0.0, 1.0]]), "velocity", 0.05)
    assert abs(s.headings[0] - np.pi / 2) < 0.05 and s.positions[0, 1] > 5


@settings(max_examples=150, deadline=None)
@given(
    y=st.floats(2.5, 17.5), x0=st.floats(1, 9.5), reach=st.floats(0.5, 40), angle=st.floats(-1.2, 1.2),
    r=st.floats(0.05, 0.5),
)
def test_no_tunnelling(y, x0, reach, angle, r):
    w = make_world(THIN)
    start = np.array([[x0, y]])
    if w.clearance(start, r)[0] < r:
        return
    end = start + reach * np.array([[np.cos(angle), np.sin(angle)]])
    pos, blocked = resolve_motion(w, start, end, r, 0.05)
    segs, _ = w.segments()
    # the centre's path (to the first contact, then the slide) never crosses
    # a segment and the body never ends inside one
    s = swept_contact_fraction(np.repeat(start, len(segs), 0), np.repeat(end - start, len(segs), 0),
                               segs[:, 0], segs[:, 1], r).min()
    contact = start + (end - start) * min(s, 1.0)
    for a, b in ((start, contact), (contact, pos)):
        leg = b - a
        L = np.linalg.norm(leg)
        if L > 1e-9:
            t = ray_segment_distance(a[:, None, :], (leg / L)[:, None, :], segs[None, :, 0], segs[None, :, 1])
            assert np.all(t >= L - 1e-9)
    assert w.clearance(pos, r)[0] >= r - 1e-6
    crosses = end[0, 0] > 9.95 - r
    if crosses and abs(np.tan(angle) * (10 - x0) + y - 10) < 7:
        assert blocked[0]


def test_swept_contact_fraction_hand_case():
    a = np.array([[5.0, -10.0]])
    b = np.array([[5.0, 10.0]])
    s = swept_contact_fraction(np.array([[0.0, 0.0]]), np.array([[10.0, 0.0]]), a, b, 1.0)
    assert s[0] == pytest.approx(0.4)  # contact when the centre is at x = 4
    s = swept_contact_fraction(np.array([[0.0, 0.0]]), np.array([[-10.0, 0.0]]), a, b, 1.0)
    assert np.isinf(s[0])
    # end-point contact: passing just past the tip
    s = swept_contact_fraction(np.array([[0.0, 10.5]]), np.array([[10.0, 0.0]]), a, b, 1.0)
    assert s[0] == pytest.approx((5 - np.sqrt(0.75)) / 10)


def test_a_body_overlapping_a_segment_end_backs_out_past_it():
    a, b = np.array([[0.0, -2.0]]), np.array([[0.0, 0.0]])  # a face along x = 0 ending at the origin

    def s(p, d):
        return swept_contact_fraction(np.array([p]), np.array([d]), a, b, 0.2)[0]

    # overlapping the end point: a step that nears it for a moment and ends farther away is free
    assert np.isinf(s([-0.03, 0.13], [0.05, 0.01]))
    assert s([-0.1, 0.15], [-0.02, -0.1]) == 0.0  # ends nearer (beside the face): stopped
    assert s([-0.1, -1.0], [0.05, 0.0]) == 0.0  # straight into the face
    assert s([-0.01, -1.0], [0.05, 0.0]) == 0.0  # through it, ending farther on the other side
    assert np.isinf(s([-0.1, -1.0], [-0.05, 0.0]))  # straight out


def test_moving_obstacle_cannot_pass_through_agent():
    w = make_world([{"moving": {"circle": {"center": [5, 10], "radius": 1}, "velocity": [30, 0]}}])
    still = np.array([[6.2, 10.0]])
    pos, blocked = resolve_motion(w, still, still.copy(), 0.2, 0.05)
    assert blocked[0]
    # it is pushed ahead of the obstacle, not run over
    assert pos[0, 0] > still[0, 0]


def test_moving_obstacle_pushes_a_still_agent_without_overlap():
    w = make_world([{"moving": {"circle": {"center": [5, 10], "radius": 1}, "velocity": [1.5, 0]}}])
    pos = np.array([[7.0, 10.3], [9.0, 12.5]])  # in its path, and clear of it
    r, dt = 0.3, 0.05
    for _ in range(80):
        pos, _ = resolve_motion(w, pos, pos.copy(), r, dt)
        w.step(dt)
        assert np.all(w.clearance(pos, r) >= r - 1e-6)
    # pushed ahead, then (0.3 off the obstacle's centre line) slid aside off its path and left behind
    assert 7.5 < pos[0, 0] < 5 + 80 * 1.5 * dt and abs(pos[0, 1] - 10.0) >= 1.0 + r - 0.05
    assert np.allclose(pos[1], [9.0, 12.5])  # the agent off its path never moved


def test_moving_obstacle_met_head_on_pushes_at_its_velocity():
    w = make_world([{"moving": {"circle": {"center": [5, 10], "radius": 1}, "velocity": [1.5, 0]}}])
    pos = np.array([[6.4, 10.0]])
    r, dt = 0.3, 0.05
    for _ in range(20):
        pos, _ = resolve_motion(w, pos, pos.copy(), r, dt)
        w.step(dt)
    assert pos[0, 0] == pytest.approx(5 + 20 * 1.5 * dt + 1.0 + r, abs=0.05)  # ahead of it, touching
    assert pos[0, 1] == pytest.approx(10.0, abs=1e-6)


def test_moving_obstacle_passing_beside_does_not_drag_an_agent():
    """A frictionless contact: an obstacle sliding past an agent pressing on it pushes only along the normal."""
    w = make_world([{"moving": {"circle": {"center": [5, 10], "radius": 1}, "velocity": [0.0, 1.0]}}])
    pos = np.array([[6.31, 10.0]])  # beside it, pressing into its side at 0.5 while it moves along y at 1
    r, dt = 0.3, 0.05
    touched = 0
    for _ in range(20):
        pos, blocked = resolve_motion(w, pos, pos + [[-0.5 * dt, 0.0]], r, dt)
        touched += int(blocked[0])
        w.step(dt)
        assert w.clearance(pos, r)[0] >= r - 1e-6
    assert touched >= 5
    assert abs(pos[0, 1] - 10.0) < 0.2  # the obstacle moved 1.0 along y; carried, the agent would have too


def test_agent_pressing_into_a_static_corner_slides_off_it():
    """A frictionless contact with a still obstacle too: the part of the move into the corner is lost, the rest kept."""
    w = make_world([{"polygon": [[5.0, 5.0], [8.0, 4.7], [8.0, 5.3]]}])  # a thin spike, its tip at (5, 5)
    r, dt = 0.2, 0.05
    pos = np.array([[4.8, 5.1]])  # just off the tip (0.22 from it), level with the spike's upper side
    step = np.array([[1.0, 0.0]]) * dt  # to the right: into the tip, then along the upper face
    touched = 0
    for _ in range(60):
        pos, blocked = resolve_motion(w, pos, pos + step, r, dt)
        touched += int(blocked[0])
        assert w.clearance(pos, r)[0] >= r - 1e-6
    assert touched >= 1
    assert pos[0, 0] > 7.0 and pos[0, 1] > 5.2  # it went on along the face (stopped at the tip: x < 5)


def test_agent_driven_straight_at_a_face_stops_on_it():
    w = make_world(THIN)
    pos, blocked = resolve_motion(w, np.array([[9.0, 10.0]]), np.array([[10.5, 10.0]]), 0.3, 0.05)
    assert blocked[0]
    assert pos[0, 0] == pytest.approx(9.95 - 0.3, abs=1e-5) and pos[0, 1] == pytest.approx(10.0, abs=1e-9)


def test_agent_moving_into_a_moving_obstacle_keeps_its_sliding_motion():
    w = make_world([{"moving": {"circle": {"center": [5, 10], "radius": 1}, "velocity": [0.0, 0.0]}}])
    start = np.array([[6.3, 10.0]])  # touching its right side, moving left and up
    pos, blocked = resolve_motion(w, start, start + [[-0.1, 0.1]], 0.3, 0.05)
    assert blocked[0]
    assert pos[0, 1] > 10.05  # the upward part of the move is kept; the part into the face is not
    assert w.clearance(pos, 0.3)[0] >= 0.3 - 1e-6


def test_agent_overrun_by_a_moving_obstacle_walks_out():
    w = make_world([{"moving": {"circle": {"center": [5, 10], "radius": 2}, "velocity": [0.0, 0.0]}}])
    inside = np.array([[5.5, 10.0]])
    pos, blocked = resolve_motion(w, inside, inside + [[3.0, 0.0]], 0.3, 0.05)
    assert not blocked[0] and pos[0, 0] == pytest.approx(8.5)
    outside = np.array([[8.0, 10.0]])
    pos, blocked = resolve_motion(w, outside, outside - [[3.0, 0.0]], 0.3, 0.05)
    assert blocked[0] and pos[0, 0] == pytest.approx(7.3, abs=0.02)  # the circle is a polygon


def test_clip_norm_kernels_agree_exactly():
    import swarmshape.world.dynamics as dyn
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(4)
    v = rng.normal(0, 2.0, (2000, 2))
    v[:3] = [[0.0, 0.0], [np.nan, 1.0], [np.inf, 0.0]]
    v[3:6] *= 1e-300
    impls = [dyn.clip_norm_loops] + ([dyn._clip_compiled] if have_numba() else [])
    with np.errstate(invalid="ignore"):
        ref = dyn.clip_norm_numpy(v, 1.5)
        for impl in impls:
            np.testing.assert_array_equal(impl(v, 1.5), ref)
        np.testing.assert_array_equal(dyn.clip_norm(v, 1.5), ref)
    assert np.nanmax(np.linalg.norm(ref[3:], axis=1)) <= 1.5 + 1e-12
