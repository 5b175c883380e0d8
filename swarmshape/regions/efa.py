"""Elliptic Fourier analysis of closed contours (Chapter 5, Eqs. 5.6–5.8; Kuhl & Giardina 1982).

Pure functions over ``(k, 2)`` arrays. The thesis stresses that sensed
obstacle points arrive unordered; :func:`free_space_profile` turns pooled points
into an ordered, closed contour of the free space around a centre (the nearest
point in each bearing sector), which :func:`efa_coefficients` then fits.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "efa_coefficients",
    "efa_offsets",
    "efa_reconstruct",
    "efa_fit",
    "free_space_profile",
    "profile_contour",
]


def _segments(contour: np.ndarray):
    p = np.asarray(contour, dtype=float)
    d = np.diff(np.vstack([p, p[:1]]), axis=0)
    dt = np.sqrt(np.einsum("ij,ij->i", d, d))
    keep = dt > 1e-12  # repeated points carry no length
    return p, d[keep], dt[keep]


def efa_coefficients(contour: np.ndarray, harmonics: int) -> np.ndarray:
    """EFA coefficients ``(harmonics, 4)``: ``[α_n, β_n, γ_n, δ_n]`` of Eq. 5.7.

    ``contour`` is an ordered ``(k, 2)`` ring (not repeated at the end); the
    parameter ``t_i`` is the arc length, ``V`` the perimeter.
    """
    _, d, dt = _segments(contour)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    V = t[-1]
    n = np.arange(1, harmonics + 1)[:, None]
    phi = 2 * np.pi * n * t[None, :] / V
    dcos = np.cos(phi[:, 1:]) - np.cos(phi[:, :-1])
    dsin = np.sin(phi[:, 1:]) - np.sin(phi[:, :-1])
    const = V / (2 * n[:, 0] ** 2 * np.pi**2)
    rx, ry = d[:, 0] / dt, d[:, 1] / dt
    return np.stack(
        [const * (dcos @ rx), const * (dsin @ rx), const * (dcos @ ry), const * (dsin @ ry)], axis=1
    )


def efa_offsets(contour: np.ndarray) -> tuple[float, float]:
    """The offsets ``α_0, γ_0`` of Eq. 5.8 (the contour's centre of the first term)."""
    p, d, dt = _segments(contour)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    V = t[-1]
    cum_d = np.vstack([[0.0, 0.0], np.cumsum(d, axis=0)[:-1]])  # Σ_{j<i} ΔR_j
    cum_t = t[:-1]  # Σ_{j<i} Δt_j
    xi = cum_d[:, 0] - d[:, 0] / dt * cum_t
    eta = cum_d[:, 1] - d[:, 1] / dt * cum_t
    t2 = t[1:] ** 2 - t[:-1] ** 2
    a0 = np.sum(d[:, 0] / (2 * dt) * t2 + xi * dt) / V + p[0, 0]
    c0 = np.sum(d[:, 1] / (2 * dt) * t2 + eta * dt) / V + p[0, 1]
    return float(a0), float(c0)


def efa_reconstruct(coeffs: np.ndarray, offsets: tuple[float, float], k: int = 100) -> np.ndarray:
    """``k`` points ``(k, 2)`` of the contour of Eq. 5.6 from its coefficients."""
    s = np.linspace(0.0, 1.0, k, endpoint=False)
    n = np.arange(1, len(coeffs) + 1)[:, None]
    c, si = np.cos(2 * np.pi * n * s), np.sin(2 * np.pi * n * s)
    x = offsets[0] + coeffs[:, 0] @ c + coeffs[:, 1] @ si
    y = offsets[1] + coeffs[:, 2] @ c + coeffs[:, 3] @ si
    return np.stack([x, y], axis=1)


def efa_fit(contour: np.ndarray, harmonics: int = 14, k: int = 100) -> np.ndarray:
    """Fit ``harmonics`` EFA terms to an ordered ring and return ``k`` boundary points."""
    return efa_reconstruct(efa_coefficients(contour, harmonics), efa_offsets(contour), k)


def free_space_profile(points: np.ndarray, center, r_max: float, bins: int = 72) -> np.ndarray:
    """Clearance ``(bins,)`` against bearing from ``center``: nearest sensed point per sector.

    Sectors with no point read ``r_max`` (free as far as the swarm can tell).
    This orders the unordered pooled points by bearing (Fig. 6.3's profile too).
    """
    prof = np.full(bins, float(r_max))
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p):
        rel = p - np.asarray(center, dtype=float)
        ang = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), 2 * np.pi)
        idx = np.minimum((ang / (2 * np.pi) * bins).astype(np.int64), bins - 1)
        np.minimum.at(prof, idx, np.hypot(rel[:, 0], rel[:, 1]))
    return prof


def profile_contour(profile: np.ndarray, center, margin: float = 0.0) -> np.ndarray:
    """The closed contour ``(bins, 2)`` of a free-space profile, pulled in by ``margin``."""
    bins = len(profile)
    ang = (np.arange(bins) + 0.5) * 2 * np.pi / bins
    r = np.maximum(np.asarray(profile, dtype=float) - margin, 1e-6)
    return np.asarray(center, dtype=float) + np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
