"""Row gathers for ``(N, 2)`` arrays on the per-step paths.

``a[idx]`` and ``a[mask]`` on a 2-D array go through numpy's general advanced
indexing, which is about ten times slower than :func:`numpy.take` /
:func:`numpy.compress` along axis 0 for the long pair lists of a 1,000-agent
swarm (measured with numpy 2.4; see docs/performance.md). These helpers name
the fast forms so the hot paths read like the plain ones.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rows", "where_rows", "rowdot", "exp_decay"]


def rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` for an integer index along axis 0."""
    return np.take(a, idx, axis=0)


def where_rows(mask: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``a[mask]`` for a boolean ``mask`` along axis 0."""
    return np.compress(mask, a, axis=0)


def rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of two ``(P, 2)`` arrays, ``(P,)``."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


def exp_decay(x: np.ndarray, scale: float) -> np.ndarray:
    """``np.exp(-x / scale)`` in one new array (the same numbers).

    For pair-sized arrays: each fresh temporary of a few megabytes costs
    its page faults, and the plain expression makes three.
    """
    out = np.negative(x)
    out /= scale
    return np.exp(out, out=out)
