"""Optional compiled kernels (the ``fast`` extra: numba).

The per-step hot paths are numpy array functions. A few of them are
op-count bound at the sizes a step works on (a tuning step evaluates Θ_i for
30 agents × 50 particles 50 times: each numpy operation touches only a few
thousand numbers, and about a hundred of them run per evaluation). For those
a fused loop compiled with numba does the same arithmetic without
temporaries. numba is optional: :func:`backend` resolves a ``kernel``
parameter (``auto | numpy | numba``) to the implementation to use, and the
numpy one stays the reference the compiled one is tested against.

Compilation happens on first use, never at import.
"""

from __future__ import annotations

import functools
import importlib.util
import os

__all__ = ["KERNELS", "backend", "have_numba", "njit"]

#: accepted values of a ``kernel`` parameter
KERNELS = ("auto", "numpy", "numba")


def have_numba() -> bool:
    """Whether the compiled kernels are used: numba is installed (the ``fast`` extra).

    The environment variable ``SWARMSHAPE_NO_NUMBA=1`` makes it ``False``
    (every ``auto`` kernel then runs its numpy twin — the results are the
    same, only slower; for benchmarks and for checking that claim).
    """
    if os.environ.get("SWARMSHAPE_NO_NUMBA", "") not in ("", "0"):
        return False
    return _numba_installed()


@functools.cache
def _numba_installed() -> bool:
    return importlib.util.find_spec("numba") is not None


def backend(kernel: str) -> str:
    """``"numba"`` or ``"numpy"`` for a ``kernel`` parameter.

    ``auto`` picks numba when it is installed; ``numba`` without numba
    installed raises ``ValueError`` naming the extra to install.
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel: must be one of {', '.join(KERNELS)}, got {kernel!r}")
    if kernel == "numba" and not _numba_installed():
        raise ValueError("kernel: 'numba' needs numba (pip install 'swarmshape[fast]')")
    if kernel == "auto":
        return "numba" if have_numba() else "numpy"
    return kernel


def forced_kernel(kernel: str) -> str:
    """``kernel`` (``numpy`` | ``numba``) checked for a ``force_kernel`` test seam.

    With ``numba`` and numba absent the plain-Python loop twins run, which is
    how the tests compare them with the numpy paths.
    """
    if kernel not in ("numpy", "numba"):
        raise ValueError(f"kernel must be 'numpy' or 'numba', got {kernel!r}")
    return kernel


def njit(fn):
    """``numba.njit(fn)`` compiled lazily on the first call (no fast-math: IEEE arithmetic).

    The machine code is cached on disk (numba's ``cache=True``: next to the
    module, or in numba's user cache directory when that is read-only), so
    only the first process on a machine pays the 1-2 s compile per kernel.
    """
    compiled = None

    @functools.wraps(fn)
    def call(*args):
        nonlocal compiled
        if compiled is None:
            import numba

            compiled = numba.njit(cache=True, nogil=True)(fn)
        return compiled(*args)

    call.py_func = fn
    return call
