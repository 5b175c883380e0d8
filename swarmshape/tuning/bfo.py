"""Bacterial foraging optimisation (Appendix 2, Table 3.2), batched over problems."""

from __future__ import annotations

import numpy as np

from ..accel import PARALLEL_MIN, have_numba, njit_parallel, prange
from .base import Best, Tuner, check_int, check_range, initial_population

__all__ = ["BFO", "bfo_steps", "swarming_cost", "swarming_cost_loops", "swarming_cost_numpy"]


def swarming_cost(X: np.ndarray, d_attract: float, w_attract: float, h_repel: float, w_repel: float) -> np.ndarray:
    """Cell-to-cell signalling ``J_cc`` ``(B, S)`` of Appendix 2 Eq. (4).

    Eq. (4) as printed has lost its exponentials; Passino's form is used:
    ``Σ_i −d_att exp(−w_att |θ − θ_i|²) + Σ_i h_rep exp(−w_rep |θ − θ_i|²)``
    (unit-box coordinates).

    With numba, a compiled loop over each pair once
    (:func:`swarming_cost_loops`: 3.6× faster on one thread and 6.5× on two at
    20 problems × 100 bacteria,
    where the ``B·S²`` exponentials are nearly all of a BFO step's work);
    it equals :func:`swarming_cost_numpy` to rounding (its sums run in
    another order and it uses the C library's ``exp``), so a search with
    numba and one without can part ways after a near tie.
    """
    X = np.ascontiguousarray(X, dtype=float)
    if have_numba():
        b, s, _ = X.shape
        run = _swarming_compiled.parallel if b * s * s >= PARALLEL_MIN else _swarming_compiled
        return run(X, float(d_attract), float(w_attract), float(h_repel), float(w_repel))
    return swarming_cost_numpy(X, d_attract, w_attract, h_repel, w_repel)


def swarming_cost_numpy(X: np.ndarray, d_attract: float, w_attract: float, h_repel: float,
                        w_repel: float) -> np.ndarray:
    """:func:`swarming_cost` as numpy array expressions over the ``(B, S, S)`` squared distances."""
    sq = np.einsum("bid,bid->bi", X, X)
    d2 = np.maximum(sq[:, :, None] + sq[:, None, :] - 2.0 * (X @ X.transpose(0, 2, 1)), 0.0)
    return (-d_attract * np.exp(-w_attract * d2) + h_repel * np.exp(-w_repel * d2)).sum(axis=2)


def swarming_cost_loops(X, d_attract, w_attract, h_repel, w_repel):
    """:func:`swarming_cost` as one pass over each unordered pair of each problem: ``(B, S)``.

    The signal is symmetric in the pair, so each pair's two exponentials are
    computed once and added to both bacteria; each bacterium's own term is
    ``h_rep − d_att`` (distance 0). A prange loop over the problems (each
    row its own iteration: the same numbers for any thread count).
    """
    b, s, dim = X.shape
    out = np.full((b, s), h_repel - d_attract)
    for p in prange(b):
        for i in range(s):
            for k in range(i + 1, s):
                d2 = 0.0
                for d in range(dim):
                    t = X[p, i, d] - X[p, k, d]
                    d2 += t * t
                f = -d_attract * np.exp(-w_attract * d2) + h_repel * np.exp(-w_repel * d2)
                out[p, i] += f
                out[p, k] += f
    return out


_swarming_compiled = njit_parallel(swarming_cost_loops)


def bfo_steps(X: np.ndarray, rng: np.random.Generator, *, chemotaxis: int, swim: int, reproduction: int,
              elimination: int, p_eliminate: float, step: float, swarming: tuple[float, float, float, float],
              best: Best):
    """Generator of the BFO loops over an unevaluated population ``X`` ``(B, S, D)``.

    Chemotaxis (Eq. 3): a tumble in a random unit direction of length
    ``step`` (always taken), then up to ``swim`` further steps while the cost
    falls (Passino's loop);
    swarming (Eq. 4) added to the cost; reproduction (Eqs. 5–6): after each
    chemotactic loop the healthier half (lowest accumulated cost) is copied
    over the other half; elimination–dispersal: each bacterium moves to a
    random place with probability ``p_eliminate``. Yields populations,
    receives costs; returns the final population and its costs.
    """
    n, s, dim = X.shape
    half = s // 2
    for _ in range(elimination):
        for _ in range(reproduction):
            F = yield X
            J = F + swarming_cost(X, *swarming)
            health = J.copy()
            for _ in range(chemotaxis):
                # tumble: one step in a random unit direction, taken whatever it costs
                d = rng.uniform(-1.0, 1.0, X.shape)
                d /= np.maximum(np.linalg.norm(d, axis=2, keepdims=True), 1e-12)
                X = np.clip(X + step * d, 0.0, 1.0)
                F = yield X
                J = F + swarming_cost(X, *swarming)
                moving = np.ones((n, s), dtype=bool)
                for _ in range(swim):  # swim on while the cost falls
                    Xn = np.where(moving[..., None], np.clip(X + step * d, 0.0, 1.0), X)
                    F = yield Xn
                    Jn = F + swarming_cost(Xn, *swarming)
                    better = moving & (Jn < J)
                    X = np.where(better[..., None], Xn, X)
                    J = np.where(better, Jn, J)
                    moving = better
                    if not moving.any():
                        break
                health += J
            # reproduction: the healthier half splits, the other half dies
            # (an odd population keeps its median bacterium once)
            order = np.argsort(health, axis=1, kind="stable")
            idx = np.concatenate([order[:, :half], order[:, : s - half]], axis=1)
            X = np.take_along_axis(X, idx[..., None], axis=1)
            J = np.take_along_axis(J, idx, axis=1)
        # elimination and dispersal
        gone = rng.random((n, s)) < p_eliminate
        gone[:, 0] = False  # the best survives
        X = np.where(gone[..., None], rng.random(X.shape), X)
    F = yield X
    return X, F


class BFO(Tuner):
    """Bacterial foraging optimisation (Appendix 2).

    Parameters
    ----------
    bacteria, chemotaxis, swim, reproduction, elimination, p_eliminate
        Table 3.2: 100 bacteria, 5 chemotactic steps, 4 swims, 4
        reproductions, 2 elimination–dispersal events, probability 0.25.
    step
        Run length ``C(i)`` as a fraction of each bound's width.
    d_attract, w_attract, h_repel, w_repel
        Cell-to-cell signalling of Eq. (4) (Passino's 0.1, 0.2, 0.1, 10).
    """

    name = "bfo"

    def __init__(self, *, bacteria: int = 100, chemotaxis: int = 5, swim: int = 4, reproduction: int = 4,
                 elimination: int = 2, p_eliminate: float = 0.25, step: float = 0.05, d_attract: float = 0.1,
                 w_attract: float = 0.2, h_repel: float = 0.1, w_repel: float = 10.0):
        self.bacteria = bacteria
        self.chemotaxis = chemotaxis
        self.swim = swim
        self.reproduction = reproduction
        self.elimination = elimination
        self.p_eliminate = p_eliminate
        self.step = step
        self.d_attract = d_attract
        self.w_attract = w_attract
        self.h_repel = h_repel
        self.w_repel = w_repel

    def validate(self) -> list[str]:
        p = self.get_params()
        out = check_int(p, "bacteria", 2)
        for k in ("chemotaxis", "reproduction", "elimination"):
            out += check_int(p, k, 1)
        out += check_int(p, "swim", 0)
        out += check_range(p, "p_eliminate", 0.0, 1.0) + check_range(p, "step", 0.0, 1.0, lo_open=True)
        for k in ("d_attract", "w_attract", "h_repel", "w_repel"):
            out += check_range(p, k, 0.0, 1e6)
        return out

    def swarming_(self) -> tuple[float, float, float, float]:
        return (self.d_attract, self.w_attract, self.h_repel, self.w_repel)

    def _search(self, n, dim, rng, x0, best):
        X = initial_population(rng, n, self.bacteria, dim, x0)
        yield from bfo_steps(X, rng, chemotaxis=self.chemotaxis, swim=self.swim, reproduction=self.reproduction,
                             elimination=self.elimination, p_eliminate=self.p_eliminate, step=self.step,
                             swarming=self.swarming_(), best=best)
