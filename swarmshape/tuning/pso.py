"""Particle swarm optimisation (Appendix 1, Table 3.1), batched over problems."""

from __future__ import annotations

import numpy as np

from .base import Best, Tuner, check_int, check_range, initial_population

__all__ = ["PSO", "pso_steps"]


def pso_steps(X: np.ndarray, V: np.ndarray, F: np.ndarray, rng: np.random.Generator, iterations: int,
              w: float, c1: float, c2: float, best: Best):
    """Generator of PSO iterations from an evaluated population ``X`` ``(B, P, D)`` with costs ``F``.

    Velocity and position updates of Appendix 1 Eqs. (1)–(2):
    ``v ← w v + c1 r1 (pbest − x) + c2 r2 (gbest − x)``, ``x ← x + v``, kept
    in the unit box (a particle leaving it stops at the wall). Yields each
    new population and receives its costs; ``iterations`` counts updates.
    """
    pbest, pbest_f = X.copy(), F.copy()
    n, p, dim = X.shape
    # Whole-shape operands only: an operand broadcast along the short last
    # axis (D = 4) makes numpy loop 4 numbers at a time (3-5x slower here).
    for _ in range(iterations):
        g = np.repeat(best.x, p, axis=0).reshape(X.shape)
        r = rng.random((2,) + X.shape)  # r1, r2 in one draw
        r[0] *= c1
        pbest_x = pbest - X
        r[0] *= pbest_x
        r[1] *= c2
        g -= X
        r[1] *= g
        V = w * V
        V += r[0]
        V += r[1]
        Xn = X + V
        np.maximum(Xn, 0.0, out=Xn)
        np.minimum(Xn, 1.0, out=Xn)
        V *= (Xn > 0.0) & (Xn < 1.0)  # a particle at the box's wall stops there
        X = Xn
        F = yield X
        better = F < pbest_f
        np.copyto(pbest, X, where=np.repeat(better, dim).reshape(X.shape))  # masked copies: no gathers
        np.minimum(pbest_f, F, out=pbest_f)
    return pbest, pbest_f


class PSO(Tuner):
    """Particle swarm optimisation (Appendix 1).

    Parameters
    ----------
    particles, iterations
        Population size and number of velocity updates (Table 3.1: 50, 50).
    w, c1, c2
        Inertia and the personal/social weights (Table 3.1: 0.5, 1.5, 1.5).
    v0
        Initial speed range as a fraction of each bound's width.
    """

    name = "pso"

    def __init__(self, *, particles: int = 50, iterations: int = 50, w: float = 0.5, c1: float = 1.5,
                 c2: float = 1.5, v0: float = 0.1):
        self.particles = particles
        self.iterations = iterations
        self.w = w
        self.c1 = c1
        self.c2 = c2
        self.v0 = v0

    def validate(self) -> list[str]:
        p = self.get_params()
        return (check_int(p, "particles", 2) + check_int(p, "iterations", 1) + check_range(p, "w", 0.0, 1.0)
                + check_range(p, "c1", 0.0, 4.0) + check_range(p, "c2", 0.0, 4.0) + check_range(p, "v0", 0.0, 1.0))

    def _search(self, n, dim, rng, x0, best):
        X = initial_population(rng, n, self.particles, dim, x0)
        V = (rng.random(X.shape) * 2 - 1) * self.v0
        F = yield X
        yield from pso_steps(X, V, F, rng, self.iterations - 1, self.w, self.c1, self.c2, best)
