"""PSO-assisted bacterial foraging, PSOABG (Fig. 3.9): BFO normally, PSO where the agent stalls."""

from __future__ import annotations

import numpy as np

from .base import Tuner
from .bfo import BFO
from .pso import PSO

__all__ = ["PSOABG"]


class PSOABG(Tuner):
    """BFO for every problem, PSO for the problems whose agent has stalled (Fig. 3.9).

    :meth:`minimize` takes ``stalled`` ``(B,)`` (the ``apf`` strategy marks
    an agent that has not moved for a while away from its target); those
    problems are solved by PSO, the others by BFO.

    Parameters
    ----------
    particles, iterations, w, c1, c2
        The PSO part (Table 3.1).
    bacteria, chemotaxis, swim, reproduction, elimination, p_eliminate, step
        The BFO part (Table 3.2).
    """

    name = "psoabg"

    def __init__(self, *, particles: int = 50, iterations: int = 50, w: float = 0.5, c1: float = 1.5,
                 c2: float = 1.5, bacteria: int = 100, chemotaxis: int = 5, swim: int = 4, reproduction: int = 4,
                 elimination: int = 2, p_eliminate: float = 0.25, step: float = 0.05):
        self.particles = particles
        self.iterations = iterations
        self.w = w
        self.c1 = c1
        self.c2 = c2
        self.bacteria = bacteria
        self.chemotaxis = chemotaxis
        self.swim = swim
        self.reproduction = reproduction
        self.elimination = elimination
        self.p_eliminate = p_eliminate
        self.step = step

    def parts_(self) -> tuple[PSO, BFO]:
        p = self.get_params()
        pso = PSO(**{k: p[k] for k in ("particles", "iterations", "w", "c1", "c2")})
        bfo = BFO(**{k: p[k] for k in ("bacteria", "chemotaxis", "swim", "reproduction", "elimination",
                                       "p_eliminate", "step")})
        return pso, bfo

    def validate(self) -> list[str]:
        pso, bfo = self.parts_()
        return pso.validate() + bfo.validate()

    def start(self, n_problems, lo, hi, rng, x0=None):
        """A plain BFO search (use :meth:`minimize` to hand stalled problems to PSO)."""
        return self.parts_()[1].start(n_problems, lo, hi, rng, x0)

    def minimize(self, objective, n_problems, lo, hi, rng, x0=None, rows=None, stalled=None, **context):
        rows = np.arange(n_problems) if rows is None else np.asarray(rows)
        stalled = np.zeros(n_problems, dtype=bool) if stalled is None else np.asarray(stalled, dtype=bool)
        pso, bfo = self.parts_()
        dim = len(np.asarray(lo))
        best_x = np.zeros((n_problems, dim))
        best_f = np.full(n_problems, np.inf)
        for tuner, sel in ((bfo, ~stalled), (pso, stalled)):
            k = np.flatnonzero(sel)
            if len(k) == 0:
                continue
            bx, bf = tuner.minimize(objective, len(k), lo, hi, rng, None if x0 is None else np.asarray(x0)[k],
                                    rows=rows[k])
            best_x[k], best_f[k] = bx, bf
        return best_x, best_f
