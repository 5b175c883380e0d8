"""Bat algorithm (Eqs. 3.23–3.25, Table 3.3), batched over problems."""

from __future__ import annotations

import numpy as np

from .base import Tuner, check_int, check_range, initial_population

__all__ = ["Bat", "bat_problems"]


def bat_problems(p: dict) -> list[str]:
    """Problems of the settings every bat tuner has: sizes, frequencies, loudness and pulse rate."""
    out = check_int(p, "bats", 2) + check_int(p, "iterations", 1)
    out += check_range(p, "f_min", 0.0, 10.0) + check_range(p, "f_max", 0.0, 10.0)
    out += check_range(p, "loudness", 0.0, 1.0) + check_range(p, "alpha", 0.0, 1.0, lo_open=True)
    out += check_range(p, "gamma", 0.0, 10.0)
    if not out and p["f_max"] < p["f_min"]:
        out.append(f"f_max: must be >= f_min ({p['f_min']}), got {p['f_max']}")
    return out


class Bat(Tuner):
    """Bat algorithm with frequency tuning, loudness and pulse rate.

    Each bat flies with ``f = f_min + β (f_max − f_min)``,
    ``v ← v + f (x − x*)``, ``x ← x + v`` (Eq. 3.23, with Yang's sign: toward
    the best ``x*``); with probability ``1 − r_i`` it instead takes a local
    random walk around the best, ``x* + walk ζ Ā`` (Eq. 3.24); a new point
    is kept if it is better and ``rand < A_i``, and then ``A_i ← α A_i`` and
    ``r_i = r_i(0) (1 − e^{−γ t})`` (Eq. 3.25 with the missing ``t``).

    Parameters
    ----------
    bats, iterations
        Population and iterations (50 × 50, as PSO's Table 3.1).
    f_min, f_max
        Frequency range (Table 3.3: [0, 1]).
    loudness, alpha, gamma
        ``A_0`` (Table 3.3: 1), loudness decay ``α`` and pulse-rate growth
        ``γ``. Table 3.3 gives α = 0.05, which silences a bat after one
        accepted move (see docs/interpretation.md); the default is Yang's 0.9.
    walk
        Scale of the local random walk of Eq. 3.24 (unit box).
    """

    name = "bat"

    def __init__(self, *, bats: int = 50, iterations: int = 50, f_min: float = 0.0, f_max: float = 1.0,
                 loudness: float = 1.0, alpha: float = 0.9, gamma: float = 0.9, walk: float = 0.05):
        self.bats = bats
        self.iterations = iterations
        self.f_min = f_min
        self.f_max = f_max
        self.loudness = loudness
        self.alpha = alpha
        self.gamma = gamma
        self.walk = walk

    def validate(self) -> list[str]:
        p = self.get_params()
        return bat_problems(p) + check_range(p, "walk", 0.0, 1.0)

    def _search(self, n, dim, rng, x0, best):
        X = initial_population(rng, n, self.bats, dim, x0)
        V = np.zeros_like(X)
        A = np.full((n, self.bats), float(self.loudness))
        r0 = rng.random((n, self.bats))
        r = np.zeros_like(r0)
        F = yield X
        p = self.bats

        def over_dim(a):  # (n, p) spread over (n, p, dim): no broadcast along the short last axis
            return np.repeat(a, dim, axis=1).reshape(X.shape)

        for t in range(1, self.iterations):
            xs = np.repeat(best.x, p, axis=0).reshape(X.shape)
            beta = rng.random((n, self.bats))
            f = self.f_min + beta * (self.f_max - self.f_min)
            V = V + (xs - X) * over_dim(f)  # Eq. 3.23 (toward the best)
            Xn = X + V
            np.maximum(Xn, 0.0, out=Xn)
            np.minimum(Xn, 1.0, out=Xn)
            local = rng.random((n, self.bats)) > r
            zeta = rng.uniform(-1.0, 1.0, X.shape)
            zeta *= self.walk
            zeta *= np.repeat(A.mean(axis=1), p * dim).reshape(X.shape)
            walk = xs + zeta  # Eq. 3.24
            np.maximum(walk, 0.0, out=walk)
            np.minimum(walk, 1.0, out=walk)
            np.copyto(Xn, walk, where=over_dim(local))
            Fn = yield Xn
            accept = (Fn <= F) & (rng.random((n, self.bats)) < A)
            np.copyto(X, Xn, where=over_dim(accept))
            F = np.where(accept, Fn, F)
            A = np.where(accept, self.alpha * A, A)  # Eq. 3.25
            r = np.where(accept, r0 * (1.0 - np.exp(-self.gamma * t)), r)
