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

import contextlib
import functools
import importlib.util
import multiprocessing
import os
import types
from collections.abc import Iterator

__all__ = ["KERNELS", "PARALLEL_MIN", "THREAD_VARS", "OneBlasThread", "backend", "have_numba", "njit",
           "njit_parallel", "prange", "set_threads", "single_threaded_spawn", "threads"]

#: Items (agents, pairs, segments) below which a parallel kernel runs its serial compilation: starting the
#: threads costs a few microseconds, more than the work of a small loop.
PARALLEL_MIN = 4096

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


def prange(*args):
    """``range`` in plain Python; :func:`njit_parallel` compiles it as ``numba.prange``."""
    return range(*args)


def njit_parallel(fn):
    """``fn`` compiled twice, lazily: serial, and with ``parallel=True`` for its :func:`prange` loops.

    ``call(*args)`` runs the serial machine code; ``call.parallel(*args)``
    the threaded one (as many threads as :func:`threads`). A kernel written
    for it gives every iteration of a ``prange`` loop its own outputs, so both
    return the same numbers for any thread count. ``call.py_func`` is the
    plain-Python loop (``prange`` is ``range`` there).
    """
    compiled: dict[bool, object] = {}

    def compile_(parallel: bool):
        if parallel not in compiled:
            import numba

            # the same code with numba's prange for the module's (a plain range when not parallel)
            f = types.FunctionType(fn.__code__, {**fn.__globals__, "prange": numba.prange}, fn.__name__,
                                   fn.__defaults__, fn.__closure__)
            f.__qualname__ = fn.__qualname__ + ("_parallel" if parallel else "_serial")
            compiled[parallel] = numba.njit(cache=True, nogil=True, parallel=parallel)(f)
        return compiled[parallel]

    @functools.wraps(fn)
    def call(*args):
        return compile_(False)(*args)

    def parallel(*args):
        return compile_(True)(*args)

    call.parallel = parallel
    call.py_func = fn
    return call


class OneBlasThread:
    """A reusable ``with`` block in which BLAS and LAPACK run on one thread (threadpoolctl).

    numba's threaded kernels (an OpenMP pool) and OpenBLAS (its own pthread
    pool) each keep their workers spinning for a while after a parallel
    region. A step that calls one after the other makes each wait for the
    other's spinning workers: on a 2-core machine a 100-agent λ_min
    (``eigvalsh`` of a 100 × 100 matrix) took 0.5 ms alone and 10 ms right
    after a threaded pair count. Inside a step numba's kernels own the
    cores; the step's BLAS work is small (λ_min up to a few hundred agents,
    region fits), so one thread loses nothing. The thread count is
    restored on leaving, so the user's own BLAS work is untouched.

    It does nothing where numba's kernels are not used (no contention) or
    threadpoolctl is not installed (it comes with the ``fast`` extra). The
    threadpoolctl controller (a scan of the loaded libraries, a few ms) is
    made on first use and kept.
    """

    def __init__(self) -> None:
        self.controller_ = None

    def __call__(self) -> contextlib.AbstractContextManager:
        """The ``with`` block: one BLAS thread inside, the count before restored after."""
        if not have_numba() or not _threadpoolctl_installed():
            return contextlib.nullcontext()
        if self.controller_ is None:
            from threadpoolctl import ThreadpoolController

            self.controller_ = ThreadpoolController()
        return self.controller_.limit(limits=1, user_api="blas")


@functools.cache
def _threadpoolctl_installed() -> bool:
    return importlib.util.find_spec("threadpoolctl") is not None


def threads() -> int:
    """Threads numba's parallel kernels use (1 without numba)."""
    if not have_numba():
        return 1
    import numba

    return int(numba.get_num_threads())


def set_threads(n: int) -> int:
    """Use ``n`` threads (at most the cores numba found) in the parallel kernels; the count now in use.

    ``NUMBA_NUM_THREADS`` caps it for the whole process (sweep workers start
    with 1). Without numba, nothing to set: returns 1.
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"threads: must be at least 1, got {n}")
    if not have_numba():
        return 1
    import numba

    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    return int(numba.get_num_threads())


#: thread-count variables of the BLAS/OpenMP libraries numpy and scipy may load, and of numba's parallel kernels
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
               "NUMBA_NUM_THREADS")


@contextlib.contextmanager
def single_threaded_spawn() -> Iterator[multiprocessing.context.BaseContext]:
    """A ``spawn`` context whose workers start with one BLAS thread and one numba thread each.

    A pool of one worker per core that also threads each worker
    oversubscribes the cores (λ_min's dense eigen-decomposition of a
    250-agent frame took 252 ms with two sweep workers on two cores, 5.6 ms
    alone). The variables are read when a worker imports numpy, so workers
    are spawned (not forked from this process, whose BLAS is already set
    up); values the user set are kept, and the parent's environment is
    restored.
    """
    saved = {k: os.environ.get(k) for k in THREAD_VARS}
    for k in THREAD_VARS:
        os.environ.setdefault(k, "1")
    try:
        yield multiprocessing.get_context("spawn")
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
