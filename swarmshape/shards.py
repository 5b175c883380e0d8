"""One batch of worlds on every core: :class:`ShardedBatch` steps shards of it in worker processes, in lockstep.

A :class:`~swarmshape.batch.BatchMission` steps ``B`` worlds as one array in
one process; its compiled kernels share some of each step among threads,
but most of a step of many small worlds is serial numpy. Split into
``workers`` shards of contiguous worlds, each a ``BatchMission`` in its own
single-threaded process, the worlds step on every core at once. Each
:meth:`ShardedBatch.step` sends one message to every running shard and
waits for all of them (a barrier per step, as a synchronous vector
environment); only the per-world flags come back each step, and the
summaries at the end.

A world's numbers are those of the same world in an unsharded batch up to
rounding: a shard tiles its worlds on its own plane, so their offsets, and
the last bits of their coordinates, differ (docs/architecture.md,
"Batched worlds").
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .accel import single_threaded_spawn
from .batch import BatchStepInfo
from .errors import ScenarioError
from .runtime import SimulationError

__all__ = ["ShardedBatch", "shard_bounds"]


def shard_bounds(counts: Sequence[int], workers: int) -> list[tuple[int, int]]:
    """Split worlds with ``counts`` agents into ``workers`` contiguous shards of about equal agents.

    Returns ``(first, stop)`` world ranges, none empty (as many shards as
    worlds when there are fewer worlds than ``workers``).
    """
    b = len(counts)
    k = max(1, min(int(workers), b))
    edges = np.cumsum(np.asarray(counts, dtype=float))
    bounds, first = [], 0
    for q in range(1, k):
        # the world where the running count passes q/k of the agents ends shard q; every later shard keeps one
        stop = int(np.searchsorted(edges, edges[-1] * q / k, side="left")) + 1
        stop = min(max(stop, first + 1), b - (k - q))
        bounds.append((first, stop))
        first = stop
    if b:
        bounds.append((first, b))
    return bounds


def _serve(conn, scenarios, strategy: str, params: dict) -> None:
    """A shard's process: a ``BatchMission`` of its worlds, stepping when told (``(op, arg)`` messages)."""
    from .batch import BatchMission
    from .control import strategies
    from .errors import SwarmshapeError

    try:
        batch = BatchMission(scenarios, strategies.make(strategy, params))
    except SwarmshapeError as err:
        conn.send(("error", f"{type(err).__name__}: {err}"))
        return
    conn.send(("ok", None))
    while True:
        try:
            op, arg = conn.recv()
        except EOFError:  # the caller's process has gone: nobody to answer
            return
        if op == "close":
            return
        try:
            conn.send(("ok", _answer(batch, op, arg)))
        except SwarmshapeError as err:
            conn.send(("error", f"{type(err).__name__}: {err}"))


def _answer(batch, op: str, arg):
    """What a shard's batch answers to ``op``."""
    if op == "reset":
        batch.reset(arg)
        return None
    if op == "step":
        info = batch.step()
        return info.step, info.t, info.replanned, info.done, info.running, info.reached_fraction
    if op == "results":
        return batch.results()
    raise ValueError(f"unknown shard operation {op!r}")


def _stop(procs, conns) -> None:
    """Tell every shard to stop and wait for it (a finalizer: runs at :meth:`ShardedBatch.close` or exit)."""
    for c in conns:
        try:
            c.send(("close", None))
        except (BrokenPipeError, OSError):
            pass  # that shard has already gone
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.terminate()


class ShardedBatch:
    """``B`` worlds in ``workers`` shards, one single-threaded process each, stepped together.

    The interface of :class:`~swarmshape.batch.BatchMission` for a batch
    that a strategy plans: ``reset(seeds)``, ``step()`` until ``done``,
    ``results()``; then :meth:`close` (or use it as a context manager).

    Parameters
    ----------
    scenarios
        The worlds (validated scenarios of one swarm design, as for ``BatchMission``).
    strategy
        A registered strategy name; each shard makes its own with ``params``.
    params
        The strategy's parameters.
    workers
        Processes (shards); at most one per world. One per core is the point.

    Raises
    ------
    ScenarioError
        ``workers`` is not a positive integer or there are no worlds.
    SimulationError
        A shard cannot build its batch or step it (the shard's own message,
        which names the field, follows the shard's worlds).
    """

    def __init__(self, scenarios, strategy: str, params: Mapping[str, Any] | None = None, *, workers: int = 2):
        from .control import strategies

        self.scenarios = list(scenarios)
        self.strategy = str(strategy)
        self.params = dict(params or {})
        self.workers = workers
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ScenarioError(f"workers: must be an integer >= 1, got {workers!r}")
        if not self.scenarios:
            raise ScenarioError("scenarios: a batch needs at least one world")
        strategies.make(self.strategy, self.params, where="params")  # bad parameters fail here, not in a shard
        self.bounds_ = shard_bounds([sc.swarm.count for sc in self.scenarios], workers)
        self.procs_, self.conns_ = [], []
        self.closer_ = weakref.finalize(self, _stop, self.procs_, self.conns_)
        with single_threaded_spawn() as ctx:
            for first, stop in self.bounds_:
                mine, theirs = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(theirs, self.scenarios[first:stop], self.strategy,
                                                        self.params), daemon=True)
                proc.start()
                theirs.close()
                self.procs_.append(proc)
                self.conns_.append(mine)
        self._gather(range(len(self.conns_)))
        self.done_ = True

    @property
    def size(self) -> int:
        """Number of worlds ``B``."""
        return len(self.scenarios)

    @property
    def done(self) -> bool:
        """True once every world has arrived or reached its time limit."""
        return self.done_

    def _gather(self, shards) -> list:
        """The answer of each shard in ``shards``; a shard's error is raised here."""
        out = []
        for s in shards:
            try:
                status, value = self.conns_[s].recv()
            except EOFError:
                self.close()
                raise SimulationError(f"shard {s} (worlds {self.bounds_[s][0]}-{self.bounds_[s][1] - 1}): its process "
                                      "ended unexpectedly") from None
            if status == "error":
                self.close()
                raise SimulationError(f"shard {s} (worlds {self.bounds_[s][0]}-{self.bounds_[s][1] - 1}): {value}")
            out.append(value)
        return out

    def reset(self, seeds) -> None:
        """Start every world: world ``b`` from ``seeds[b]``, as ``BatchMission.reset`` starts it."""
        seeds = [int(s) for s in seeds]
        if len(seeds) != self.size or any(s < 0 for s in seeds):
            raise ScenarioError(f"seeds: need {self.size} seeds >= 0, got {len(seeds)}")
        for conn, (first, stop) in zip(self.conns_, self.bounds_, strict=True):
            conn.send(("reset", seeds[first:stop]))
        self._gather(range(len(self.conns_)))
        self.live_ = list(range(len(self.conns_)))
        self.running_ = np.ones(self.size, dtype=bool)
        self.reached_ = np.zeros(self.size)
        self.step_, self.t_ = -1, 0.0
        self.done_ = False

    def step(self) -> BatchStepInfo:
        """One plant step of every shard still running (a shard whose worlds have all ended waits)."""
        if self.done_:
            raise RuntimeError("ShardedBatch.step() after every world has ended (or before reset()); call reset()")
        for s in self.live_:
            self.conns_[s].send(("step", None))
        replanned = False
        ended = set()
        for s, (step, t, planned, done, running, reached) in zip(self.live_, self._gather(self.live_), strict=True):
            first, stop = self.bounds_[s]
            self.running_[first:stop] = running
            self.reached_[first:stop] = reached
            self.step_, self.t_ = max(self.step_, step), max(self.t_, t)
            replanned |= planned
            if done:
                ended.add(s)
        self.live_ = [s for s in self.live_ if s not in ended]
        self.done_ = not self.live_
        return BatchStepInfo(self.step_, self.t_, replanned, self.done_, self.running_.copy(), self.reached_.copy())

    def results(self) -> list[dict]:
        """One summary per world (``BatchMission.results`` of each shard, in world order)."""
        for conn in self.conns_:
            conn.send(("results", None))
        rows = []
        for part in self._gather(range(len(self.conns_))):
            rows.extend(part)
        return rows

    def close(self) -> None:
        """Stop the shards' processes (idempotent)."""
        self.closer_()

    def __enter__(self) -> ShardedBatch:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
