"""BGPSO (Fig. 3.8): bacterial foraging, then PSO from the bacteria (batched)."""

from __future__ import annotations

import numpy as np

from .base import check_int
from .bfo import BFO, bfo_steps
from .pso import pso_steps

__all__ = ["BGPSO"]


class BGPSO(BFO):
    """Bacterial foraging with a PSO stage after its elimination–dispersal loop (Fig. 3.8).

    The BFO loops run as in :class:`~swarmshape.tuning.bfo.BFO`; their final
    population becomes PSO's particles (personal bests = where they are), so
    PSO shares the social information BFO lacks.

    Parameters
    ----------
    pso_iterations, w, c1, c2
        The PSO stage (Table 3.1's weights); the other parameters are BFO's.
    """

    name = "bgpso"

    def __init__(self, *, bacteria: int = 100, chemotaxis: int = 5, swim: int = 4, reproduction: int = 4,
                 elimination: int = 2, p_eliminate: float = 0.25, step: float = 0.05, d_attract: float = 0.1,
                 w_attract: float = 0.2, h_repel: float = 0.1, w_repel: float = 10.0, pso_iterations: int = 20,
                 w: float = 0.5, c1: float = 1.5, c2: float = 1.5):
        super().__init__(bacteria=bacteria, chemotaxis=chemotaxis, swim=swim, reproduction=reproduction,
                         elimination=elimination, p_eliminate=p_eliminate, step=step, d_attract=d_attract,
                         w_attract=w_attract, h_repel=h_repel, w_repel=w_repel)
        self.pso_iterations = pso_iterations
        self.w = w
        self.c1 = c1
        self.c2 = c2

    def validate(self) -> list[str]:
        from .pso import PSO

        p = self.get_params()
        pso = PSO(particles=2, iterations=1, w=p["w"], c1=p["c1"], c2=p["c2"]).validate()
        return super().validate() + check_int(p, "pso_iterations", 1) + pso

    def _search(self, n, dim, rng, x0, best):
        from .base import initial_population

        X = initial_population(rng, n, self.bacteria, dim, x0)
        X, F = yield from bfo_steps(X, rng, chemotaxis=self.chemotaxis, swim=self.swim,
                                    reproduction=self.reproduction, elimination=self.elimination,
                                    p_eliminate=self.p_eliminate, step=self.step, swarming=self.swarming_(),
                                    best=best)
        yield from pso_steps(X, np.zeros_like(X), F, rng, self.pso_iterations, self.w, self.c1, self.c2, best)
