"""Agent dynamics models and the no-tunnelling motion resolver.

A model turns a command into the *intended* next state; :func:`resolve_motion`
then stops each agent at the first obstacle surface its body would touch, so
no agent passes through an obstacle however large the step.

Command kinds
-------------
``velocity``      desired velocity ``(N, 2)`` (single integrator, Eq. 4.1)
``acceleration``  acceleration ``(N, 2)`` (double integrator, Eq. 3.1)
``wheels``        left/right wheel speeds ``(N, 2)`` (differential drive)

Every model accepts every kind, converting where needed, so a strategy never
needs to know which robot it drives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..accel import have_numba, njit
from ..arrays import rowdot, rows
from .geometry import swept_contact_fraction

__all__ = [
    "AgentState",
    "SingleIntegrator",
    "DoubleIntegrator",
    "Unicycle",
    "make_dynamics",
    "resolve_motion",
    "clip_norm",
]

COMMAND_KINDS = ("velocity", "acceleration", "wheels")


def clip_norm(v: np.ndarray, vmax: float) -> np.ndarray:
    """Scale rows of ``v`` ``(N, 2)`` down to norm ``<= vmax``.

    Runs compiled when numba is installed (:func:`clip_norm_loops`), with
    bit-identical results.
    """
    v = np.asarray(v, dtype=float)
    if v.ndim == 2 and v.shape[1] == 2 and have_numba():
        return _clip_compiled(np.ascontiguousarray(v), float(vmax))
    return clip_norm_numpy(v, vmax)


def clip_norm_numpy(v: np.ndarray, vmax: float) -> np.ndarray:
    """:func:`clip_norm` as numpy expressions (the reference)."""
    n = np.sqrt(np.einsum("ij,ij->i", v, v))
    scale = np.where(n > vmax, vmax / np.where(n > 0, n, 1.0), 1.0)
    return v * scale[:, None]


def clip_norm_loops(v, vmax):
    """:func:`clip_norm` as one pass over the rows (compiled with numba when installed)."""
    out = np.empty_like(v)
    for k in range(v.shape[0]):
        x = v[k, 0]
        y = v[k, 1]
        n = np.sqrt(x * x + y * y)
        scale = vmax / (n if n > 0 else 1.0) if n > vmax else 1.0
        out[k, 0] = x * scale
        out[k, 1] = y * scale
    return out


_clip_compiled = njit(clip_norm_loops)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]``."""
    return np.arctan2(np.sin(a), np.cos(a))


@dataclass
class AgentState:
    """Kinematic state of all agents (agent axis first)."""

    positions: np.ndarray  # (N, 2)
    velocities: np.ndarray  # (N, 2)
    headings: np.ndarray  # (N,)

    def copy(self) -> AgentState:
        return AgentState(self.positions.copy(), self.velocities.copy(), self.headings.copy())


def _heading_from_velocity(v: np.ndarray, old: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    speed = np.sqrt(np.einsum("ij,ij->i", v, v))
    return np.where(speed > eps, np.arctan2(v[:, 1], v[:, 0]), old)


class SingleIntegrator:
    """``x' = u`` with ``|u| <= max_speed`` (Eq. 4.1).

    Acceleration commands are integrated into the velocity first; wheel
    commands are read as (forward speed, turn rate) of a point robot.
    """

    name = "single_integrator"

    def __init__(self, *, max_speed: float, max_accel: float = np.inf, wheel_base: float = 0.15):
        self.max_speed = max_speed
        self.max_accel = max_accel
        self.wheel_base = wheel_base

    def intend(self, state: AgentState, command: np.ndarray, kind: str, dt: float) -> AgentState:
        if kind == "velocity":
            v = clip_norm(command, self.max_speed)
        elif kind == "acceleration":
            v = clip_norm(state.velocities + clip_norm(command, self.max_accel) * dt, self.max_speed)
        elif kind == "wheels":
            fwd = 0.5 * (command[:, 0] + command[:, 1])
            v = clip_norm(fwd[:, None] * np.stack([np.cos(state.headings), np.sin(state.headings)], 1), self.max_speed)
        else:
            raise ValueError(f"unknown command kind {kind!r}; expected one of {COMMAND_KINDS}")
        return AgentState(state.positions + v * dt, v, _heading_from_velocity(v, state.headings))


class DoubleIntegrator:
    """``x' = v, v' = u`` with ``|u| <= max_accel`` and ``|v| <= max_speed`` (Eq. 3.1).

    Velocity commands are tracked with acceleration ``(v_cmd - v) / dt``
    (saturated), the fastest the acceleration limit allows.
    """

    name = "double_integrator"

    def __init__(self, *, max_speed: float, max_accel: float, wheel_base: float = 0.15):
        self.max_speed = max_speed
        self.max_accel = max_accel
        self.wheel_base = wheel_base

    def intend(self, state: AgentState, command: np.ndarray, kind: str, dt: float) -> AgentState:
        if kind == "acceleration":
            a = command
        elif kind == "velocity":
            a = (clip_norm(command, self.max_speed) - state.velocities) / dt
        elif kind == "wheels":
            fwd = 0.5 * (command[:, 0] + command[:, 1])
            target = fwd[:, None] * np.stack([np.cos(state.headings), np.sin(state.headings)], 1)
            a = (clip_norm(target, self.max_speed) - state.velocities) / dt
        else:
            raise ValueError(f"unknown command kind {kind!r}; expected one of {COMMAND_KINDS}")
        a = clip_norm(a, self.max_accel)
        v = clip_norm(state.velocities + a * dt, self.max_speed)
        x = state.positions + v * dt
        return AgentState(x, v, _heading_from_velocity(v, state.headings))


class Unicycle:
    """Differential-drive robot: ``x' = v cos(theta), y' = v sin(theta), theta' = omega``.

    Wheel speeds ``(v_l, v_r)`` map to ``v = (v_l + v_r) / 2`` and
    ``omega = (v_r - v_l) / L`` with wheel base ``L``; each wheel is limited
    to ``max_speed``. A velocity command ``u`` is tracked by turning toward
    its bearing (``omega = k (angle(u) - theta)``, saturated at
    ``max_turn_rate``) while driving forward at ``|u| cos(error)`` (never
    backwards), the usual single-integrator-to-unicycle mapping.
    """

    name = "unicycle"

    def __init__(
        self,
        *,
        max_speed: float,
        max_accel: float = np.inf,
        wheel_base: float = 0.15,
        max_turn_rate: float = 4.0,
        turn_gain: float = 4.0,
    ):
        self.max_speed = max_speed
        self.max_accel = max_accel
        self.wheel_base = wheel_base
        self.max_turn_rate = max_turn_rate
        self.turn_gain = turn_gain

    def velocity_to_wheels(self, headings: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Wheel speeds ``(N, 2)`` that track the desired velocity ``u`` ``(N, 2)``."""
        speed = np.sqrt(np.einsum("ij,ij->i", u, u))
        err = wrap_angle(np.arctan2(u[:, 1], u[:, 0]) - headings)
        err = np.where(speed > 1e-9, err, 0.0)
        fwd = np.minimum(speed, self.max_speed) * np.maximum(np.cos(err), 0.0)
        omega = np.clip(self.turn_gain * err, -self.max_turn_rate, self.max_turn_rate)
        half = 0.5 * omega * self.wheel_base
        return np.stack([fwd - half, fwd + half], axis=1)

    def intend(self, state: AgentState, command: np.ndarray, kind: str, dt: float) -> AgentState:
        if kind == "wheels":
            wheels = command
        elif kind == "velocity":
            wheels = self.velocity_to_wheels(state.headings, command)
        elif kind == "acceleration":
            u = clip_norm(state.velocities + clip_norm(command, self.max_accel) * dt, self.max_speed)
            wheels = self.velocity_to_wheels(state.headings, u)
        else:
            raise ValueError(f"unknown command kind {kind!r}; expected one of {COMMAND_KINDS}")
        wheels = np.clip(wheels, -self.max_speed, self.max_speed)
        v = 0.5 * (wheels[:, 0] + wheels[:, 1])
        omega = (wheels[:, 1] - wheels[:, 0]) / self.wheel_base
        th0 = state.headings
        th1 = th0 + omega * dt
        # exact integration of a constant (v, omega) arc
        small = np.abs(omega) < 1e-9
        w = np.where(small, 1.0, omega)
        dx = np.where(small, v * np.cos(th0) * dt, v / w * (np.sin(th1) - np.sin(th0)))
        dy = np.where(small, v * np.sin(th0) * dt, -v / w * (np.cos(th1) - np.cos(th0)))
        disp = np.stack([dx, dy], axis=1)
        vel = disp / dt
        return AgentState(state.positions + disp, vel, wrap_angle(th1))


def make_dynamics(swarm) -> SingleIntegrator | DoubleIntegrator | Unicycle:
    """Build the dynamics model named by a scenario's ``swarm`` block."""
    kw = dict(max_speed=swarm.max_speed, max_accel=swarm.max_accel, wheel_base=swarm.wheel_base)
    if swarm.dynamics == "single_integrator":
        return SingleIntegrator(**kw)
    if swarm.dynamics == "double_integrator":
        return DoubleIntegrator(**kw)
    if swarm.dynamics == "unicycle":
        return Unicycle(**kw, max_turn_rate=swarm.max_turn_rate)
    raise ValueError(f"swarm.dynamics: unknown model {swarm.dynamics!r}")


#: how far outside a surface a resolved body is left [scenario units]: clear of it, not touching it
CONTACT_GAP = 1e-6


def resolve_motion(
    world, start: np.ndarray, end: np.ndarray, body_radius: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Move each agent until its body first touches an obstacle, then slide on it; moving obstacles push.

    Parameters
    ----------
    world
        The :class:`~swarmshape.world.world.World` (obstacles at the start of
        the step; moving obstacles are handled in their own frame, using the
        relative displacement over ``dt``).
    start, end
        Positions ``(N, 2)`` before and after the intended move.
    body_radius
        Physical radius of each agent.

    Returns
    -------
    positions : numpy.ndarray
        ``(N, 2)`` resolved positions.
    blocked : numpy.ndarray
        ``(N,)`` bool, agents whose move was cut short by contact.

    Notes
    -----
    Every contact is frictionless. An agent whose first contact in the step
    is a static obstacle slides on it for the rest of the step
    (:func:`slide_on_static`); one driven straight at a face stops there.
    An agent whose first contact in the step is a moving obstacle slides on
    it for the rest of the step (:func:`frictionless_push`): the part of its
    move into the obstacle's face is replaced by the face's own motion, so it
    is pushed ahead of the obstacle instead of being run over, and an
    obstacle passing beside it does not drag it along. The push is itself
    stopped by static obstacles (an agent crushed against a wall is left
    overlapping, and the simulator counts the contact).
    """
    delta = end - start
    moving_vel = world.moving_velocities()
    frac, seg = _first_contact(world, start, delta, body_radius, dt, moving_vel)
    blocked = frac < 1.0
    safe = short_of_contact(frac, delta)
    pos = start + delta * safe[:, None]
    n_static = len(world.static_segments)
    slid = np.flatnonzero(blocked & (seg >= 0) & (seg < n_static))
    if len(slid):
        pos[slid] = slide_on_static(world, rows(pos, slid), rows(delta, slid), seg[slid], safe[slid],
                                    body_radius, dt, moving_vel)
    pushed = np.flatnonzero(blocked & (seg >= n_static))
    if len(pushed):
        push = frictionless_push(world, rows(pos, pushed), rows(delta, pushed), seg[pushed],
                                 rows(moving_vel, seg[pushed] - n_static), safe[pushed], dt)
        p0 = rows(pos, pushed)
        f2, _ = _first_contact(world, p0, push, body_radius, dt, None)
        pos[pushed] = clear_of_the_pusher(world, p0 + push * short_of_contact(f2, push)[:, None], seg[pushed], body_radius, dt)
    return pos, blocked


def slide_on_static(world, contact: np.ndarray, delta: np.ndarray, seg: np.ndarray, done: np.ndarray,
                    body_radius: float, dt: float, moving_vel: np.ndarray) -> np.ndarray:
    """Where agents that touched a static obstacle end the step: sliding on it, a frictionless contact.

    The rest of each move loses its component into the touched face (or,
    at a vertex, into the circle round it) and keeps the rest
    (:func:`frictionless_push` with the face at rest); the slide itself
    stops at the first contact it meets, static or moving. So a body
    pressing into a corner its sensors miss slides off it, as on a moving
    obstacle, instead of standing on it for as long as its command points
    into the corner; a body driven straight at a face still stops.

    Parameters
    ----------
    contact, delta
        ``(P, 2)`` centres at contact and each agent's intended move over the step.
    seg, done
        ``(P,)`` the static segment touched and the fraction of the step moved before it.
    moving_vel
        ``(k, 2)`` the moving obstacles' velocities (their faces stop a slide too).

    Returns
    -------
    numpy.ndarray
        ``(P, 2)`` positions at the end of the step.
    """
    slide = frictionless_push(world, contact, delta, seg, np.zeros_like(contact), done, dt)
    frac, _ = _first_contact(world, contact, slide, body_radius, dt, moving_vel)
    return contact + slide * short_of_contact(frac, slide)[:, None]


def short_of_contact(frac: np.ndarray, move: np.ndarray) -> np.ndarray:
    """The fraction ``(N,)`` of each move ``(N, 2)`` to make: all of it where ``frac`` is 1 (no contact),
    else up to :data:`CONTACT_GAP` short of the contact at ``frac``, so the body rests just outside the surface."""
    length = np.sqrt(rowdot(move, move))
    return np.where(frac < 1.0, np.maximum(frac - CONTACT_GAP / np.maximum(length, 1e-12), 0.0), 1.0)


def frictionless_push(world, contact: np.ndarray, delta: np.ndarray, seg: np.ndarray, seg_vel: np.ndarray,
                      done: np.ndarray, dt: float) -> np.ndarray:
    """The rest of a step for agents that touched a moving obstacle: a frictionless contact.

    In the obstacle's frame the agent's remaining motion loses its component
    into the touched face (along the normal from the face's nearest point to
    the agent's centre) and keeps the rest: the agent slides. In the world
    frame the remaining move is ``rem − min(0, (rem − v_o τ) · n) n`` with
    ``rem = (1 − s) Δ`` the agent's own remaining move, ``v_o`` the obstacle's
    velocity and ``τ = (1 − s) dt`` the time left in the step. A still agent
    met head on is pushed at the obstacle's velocity; one the obstacle passes
    beside (motion along the face) is not carried with it.

    Parameters
    ----------
    world
        The world (its segments at the start of the step).
    contact
        ``(P, 2)`` agent centres at the moment of contact.
    delta
        ``(P, 2)`` each agent's intended move over the whole step.
    seg, seg_vel
        ``(P,)`` the touched segment and ``(P, 2)`` its velocity.
    done
        ``(P,)`` fraction of the step already moved (at contact).
    dt
        Step length [s].

    Returns
    -------
    numpy.ndarray
        ``(P, 2)`` displacement over the rest of the step.
    """
    left = (1.0 - done)[:, None]
    rem = delta * left
    segs, _ = world.segments()
    ends = rows(segs, seg) + (seg_vel * (dt * done[:, None]))[:, None, :]  # the face at the moment of contact
    e = ends[:, 1] - ends[:, 0]
    t = np.clip(rowdot(contact - ends[:, 0], e) / np.maximum(rowdot(e, e), 1e-24), 0.0, 1.0)
    normal = contact - (ends[:, 0] + t[:, None] * e)
    on_face = rowdot(normal, normal) < 1e-18  # centre on the face: its outward side (the right of the edge)
    normal[on_face] = np.stack([e[on_face, 1], -e[on_face, 0]], axis=1)
    normal = normal / np.maximum(np.sqrt(rowdot(normal, normal)), 1e-300)[:, None]
    into = np.minimum(rowdot(rem - seg_vel * dt * left, normal), 0.0)
    return rem - into[:, None] * normal


def clear_of_the_pusher(world, pos: np.ndarray, seg: np.ndarray, body_radius: float, dt: float) -> np.ndarray:
    """Move pushed bodies out of the obstacle that pushed them, where it stands at the end of the step.

    A slide (:func:`frictionless_push`) is along the touched face, or at a
    vertex along the tangent of the circle round it; past the vertex the next
    face can come within ``body_radius`` by a second-order amount. Each body
    is moved out along the normal from the nearest point of that obstacle's
    faces (at the step's end) to ``body_radius`` plus :data:`CONTACT_GAP`.
    One pass per touched obstacle (the moving obstacles are few), vectorised
    over the bodies it pushed.
    """
    segs, owner = world.moving_segments()
    ends = segs + world.moving_velocities()[:, None, :] * dt
    out = np.array(pos, dtype=float)
    touched = owner[seg - len(world.static_segments)]
    for ob in np.unique(touched):
        who = np.flatnonzero(touched == ob)
        faces = ends[owner == ob]  # (F, 2, 2)
        a, e = faces[None, :, 0], faces[None, :, 1] - faces[None, :, 0]
        p = out[who][:, None, :]
        t = np.clip(np.einsum("pfk,pfk->pf", p - a, np.broadcast_to(e, (len(who), *e.shape[1:])))
                    / np.maximum(np.einsum("pfk,pfk->pf", e, e), 1e-24), 0.0, 1.0)
        away = p - (a + t[..., None] * e)
        dist = np.sqrt(np.einsum("pfk,pfk->pf", away, away))
        k = dist.argmin(axis=1)
        d = dist[np.arange(len(who)), k]
        short = (d < body_radius) & (d > 0)
        if np.any(short):
            n = away[np.arange(len(who)), k][short] / d[short, None]
            out[who[short]] += n * (body_radius + CONTACT_GAP - d[short])[:, None]
    return out


def _first_contact(world, start, delta, body_radius, dt, moving_vel):
    """Fraction ``(N,)`` of each move before first contact (1: none) and the segment touched (-1).

    ``moving_vel`` ``None`` tests the static segments only.
    """
    n = len(start)
    frac = np.ones(n)
    seg = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return frac, seg
    step = np.sqrt(rowdot(delta, delta))
    reach = float(step.max(initial=0.0)) + body_radius + 1e-9
    n_static = len(world.static_segments)
    # moving obstacles may close in on still agents, so they are queried over
    # their own travel as well
    mv_speed = 0.0 if moving_vel is None else float(np.max(np.sqrt(rowdot(moving_vel, moving_vel)), initial=0.0))
    pi, si = world.query_segments(start, reach + mv_speed * dt)
    if moving_vel is None:
        keep = si < n_static
        pi, si = pi[keep], si[keep]
    if len(pi) == 0:
        return frac, seg
    segs, _ = world.segments()
    # only the faces an agent is outside of can stop it (obstacle rings are
    # counter-clockwise, walls clockwise: outside is the right of each edge),
    # so an agent that a moving obstacle ran over walks out of it
    p0 = rows(start, pi)
    ends = rows(segs, si)
    e = ends[:, 1] - ends[:, 0]
    w = p0 - ends[:, 0]
    facing = np.flatnonzero(e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0] <= 0.0)
    pi, si, p0, ends = pi[facing], si[facing], rows(p0, facing), rows(ends, facing)
    rel = rows(delta, pi)
    is_mv = si >= n_static
    if np.any(is_mv):
        rel[is_mv] -= rows(moving_vel, si[is_mv] - n_static) * dt
    s = swept_contact_fraction(p0, rel, ends[:, 0], ends[:, 1], body_radius)
    hit = np.flatnonzero(np.isfinite(s))
    if len(hit):
        np.minimum.at(frac, pi[hit], s[hit])
        first = hit[s[hit] <= frac[pi[hit]]]
        seg[pi[first]] = si[first]
    return frac, seg
