"""Batched ask/tell optimisers: the shared machinery of :mod:`swarmshape.tuning`.

A tuner minimises ``B`` independent problems at once (one per agent in the
``apf`` strategy), each over the same ``D``-dimensional box ``[lo, hi]``.
Internally every search works in the unit box; candidates are mapped to the
bounds before they are evaluated.

The objective takes ``(X, rows)``: ``X`` is ``(B', P, D)`` candidates in the
problem's own units for the problems ``rows`` (``(B',)`` indices into the
batch) and returns ``(B', P)`` costs. Passing ``rows`` lets a composite
tuner (``psoabg``) hand different problems to different searches.

Searches are generators: ``X = yield X_unit`` sends a population out and
receives its costs, so :class:`Search` offers ``ask()``/``tell()`` over any
of them, and :meth:`Tuner.minimize` runs one to the end.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import ClassVar

import numpy as np

from ..registry import Parameters

__all__ = ["Tuner", "Search", "Best", "Objective"]

Objective = Callable[[np.ndarray, np.ndarray], np.ndarray]


class Best:
    """Per-problem best point and cost seen so far (unit-box coordinates)."""

    def __init__(self, n_problems: int, dim: int):
        self.x = np.full((n_problems, dim), 0.5)
        self.f = np.full(n_problems, np.inf)

    def update(self, X: np.ndarray, F: np.ndarray) -> None:
        k = np.argmin(F, axis=1)
        fk = F[np.arange(len(F)), k]
        better = fk < self.f
        if better.any():
            self.f[better] = fk[better]
            self.x[better] = X[better, k[better]]


class Search:
    """One running search over a batch: ``ask()`` a population, ``tell()`` its costs.

    Properties ``best_x`` ``(B, D)`` and ``best_f`` ``(B,)`` hold the best
    point (in the problem's units) and cost of each problem so far;
    ``evaluations`` counts candidate evaluations per problem.
    """

    def __init__(self, gen: Generator, best: Best, lo: np.ndarray, hi: np.ndarray):
        self._gen = gen
        self._best = best
        self._lo, self._hi = lo, hi
        self._scale: tuple | None = None  # lo and hi - lo over a population's (P, D): no broadcast on D
        self._pending: np.ndarray | None = next(gen)
        self._evaluations = 0

    @property
    def done(self) -> bool:
        return self._pending is None

    def ask(self) -> np.ndarray:
        """The population ``(B, P, D)`` to evaluate, in the problem's units."""
        if self._pending is None:
            raise RuntimeError("the search is finished")
        shape = self._pending.shape[1:]
        if self._scale is None or self._scale[0].shape != shape:
            self._scale = (np.ascontiguousarray(np.broadcast_to(self._lo, shape)),
                           np.ascontiguousarray(np.broadcast_to(self._hi - self._lo, shape)))
        X = self._pending * self._scale[1]
        X += self._scale[0]
        return X

    def tell(self, costs: np.ndarray) -> None:
        """Costs ``(B, P)`` of the population last asked for."""
        F = np.asarray(costs, dtype=float)
        if not np.isfinite(F).all():
            F = np.where(np.isfinite(F), F, np.inf)
        self._best.update(self._pending, F)
        self._evaluations += F.shape[1]
        try:
            self._pending = self._gen.send(F)
        except StopIteration:
            self._pending = None

    @property
    def evaluations(self) -> int:
        """Candidate evaluations per problem so far."""
        return self._evaluations

    @property
    def best_x(self) -> np.ndarray:
        return self._lo + self._best.x * (self._hi - self._lo)

    @property
    def best_f(self) -> np.ndarray:
        return self._best.f.copy()


class Tuner(Parameters):
    """Base class: keyword parameters stored as given, checked by :meth:`validate`."""

    name: ClassVar[str] = "base"

    # the search itself: a generator over unit-box populations
    def _search(self, n: int, dim: int, rng: np.random.Generator, x0: np.ndarray | None, best: Best):
        raise NotImplementedError  # pragma: no cover

    def start(self, n_problems: int, lo, hi, rng: np.random.Generator, x0=None) -> Search:
        """A :class:`Search` over ``n_problems`` problems in the box ``[lo, hi]``.

        ``x0`` ``(B, D)``: an optional warm start (e.g. the previous step's
        gains), placed in the first population.
        """
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        dim = len(lo)
        best = Best(n_problems, dim)
        u0 = None
        if x0 is not None:
            u0 = np.clip((np.asarray(x0, dtype=float) - lo) / np.maximum(hi - lo, 1e-300), 0.0, 1.0)
        return Search(self._search(n_problems, dim, rng, u0, best), best, lo, hi)

    def minimize(self, objective: Objective, n_problems: int, lo, hi, rng: np.random.Generator, x0=None,
                 rows: np.ndarray | None = None, **context) -> tuple[np.ndarray, np.ndarray]:
        """Run a whole search; returns ``(best_x (B, D), best_f (B,))``.

        ``rows`` are the problems' indices passed to ``objective`` (default
        ``0 .. B-1``); ``context`` carries per-problem information a composite
        tuner may use (``stalled`` for ``psoabg``).
        """
        rows = np.arange(n_problems) if rows is None else np.asarray(rows)
        s = self.start(n_problems, lo, hi, rng, x0)
        while not s.done:
            s.tell(objective(s.ask(), rows))
        return s.best_x, s.best_f


def initial_population(rng: np.random.Generator, n: int, p: int, dim: int, x0: np.ndarray | None) -> np.ndarray:
    """Uniform ``(n, p, dim)`` population in the unit box, the warm start (if any) first."""
    X = rng.random((n, p, dim))
    if x0 is not None:
        X[:, 0] = x0
    return X


def check_int(params: dict, name: str, lo: int) -> list[str]:
    v = params[name]
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        return [f"{name}: must be an integer >= {lo}, got {v!r}"]
    return []


def check_range(params: dict, name: str, lo: float, hi: float, lo_open: bool = False) -> list[str]:
    v = params[name]
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
        return [f"{name}: must be a finite number, got {v!r}"]
    if v < lo or v > hi or (lo_open and v == lo):
        return [f"{name}: must be in {'(' if lo_open else '['}{lo}, {hi}], got {v!r}"]
    return []
