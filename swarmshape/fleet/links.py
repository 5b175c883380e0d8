"""Link statistics and the receiving end of a fleet link: what arrived, what was dropped and why.

A :class:`Receiver` holds the keys of the senders it trusts and one replay
window; every byte string it is handed is either a decoded message or a
counted drop (:class:`LinkStats`). Nothing a peer sends can raise out of it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping

import numpy as np

from .messages import MessageRefused, ReplayWindow, decode

__all__ = ["LinkStats", "Receiver", "LATENCY_SAMPLES"]

#: Latency samples kept for the percentiles (the most recent; memory stays bounded).
LATENCY_SAMPLES = 4096


class LinkStats:
    """Counts of one receiver: messages accepted per kind, drops per reason, losses, latency."""

    def __init__(self, latency_samples: int = LATENCY_SAMPLES):
        self.accepted: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self._latency = np.full(latency_samples, np.nan)
        self._n_latency = 0
        self._latency_samples = latency_samples
        self._by_kind: dict[str, list] = {}  # kind -> [samples array, count]
        self._first: dict[int, int] = {}
        self._last: dict[int, int] = {}
        self._count: Counter[int] = Counter()

    def record(self, kind: str, sender: int, seq: int, latency: float) -> None:
        """An accepted message of ``kind`` from ``sender``, ``latency`` [s] after it was sent."""
        self.accepted[kind] += 1
        self._latency[self._n_latency % len(self._latency)] = latency
        self._n_latency += 1
        own = self._by_kind.get(kind)
        if own is None:
            own = self._by_kind[kind] = [np.full(self._latency_samples, np.nan), 0]
        own[0][own[1] % self._latency_samples] = latency
        own[1] += 1
        self._first[sender] = min(self._first.get(sender, seq), seq)
        self._last[sender] = max(self._last.get(sender, seq), seq)
        self._count[sender] += 1

    def drop(self, reason: str) -> None:
        self.dropped[reason] += 1

    @property
    def lost(self) -> int:
        """Messages never received: the gaps in each sender's sequence numbers seen so far."""
        return sum(self._last[s] - self._first[s] + 1 - self._count[s] for s in self._count)

    def latency_percentiles(self, q=(50, 99), kind: str | None = None) -> tuple[float, ...]:
        """Latency percentiles [s] over the recent samples of every kind, or of ``kind`` (``nan``: none yet)."""
        samples = self._latency if kind is None else self._by_kind.get(kind, [np.full(1, np.nan)])[0]
        lat = samples[np.isfinite(samples)]
        if not len(lat):
            return tuple(float("nan") for _ in q)
        return tuple(float(v) for v in np.percentile(lat, q))

    def summary(self) -> dict:
        """The figures for a run's summary: messages, drops by reason, losses, latency p50/p99 [ms]."""
        p50, p99 = self.latency_percentiles()
        return {"messages": int(sum(self.accepted.values())), "accepted": dict(self.accepted),
                "dropped": dict(self.dropped), "lost": self.lost,
                "latency_p50_ms": 1e3 * p50, "latency_p99_ms": 1e3 * p99}


class Receiver:
    """Decodes what arrives on a link, counting every drop by reason.

    Parameters
    ----------
    keys
        Key of each trusted sender id.
    window
        Size of the per-sender replay window (messages).
    kinds
        Kinds this receiver accepts (default: every kind).
    """

    def __init__(self, keys: Mapping[int, bytes], *, window: int = 64, kinds: tuple[int, ...] | None = None):
        self.keys = dict(keys)
        self.window = window
        self.kinds = kinds
        self.window_ = ReplayWindow(window)
        self.stats_ = LinkStats()

    def receive(self, data, t_received: float):
        """The decoded message, or None when it was dropped (and counted)."""
        try:
            msg = decode(data, self.keys, self.window_, self.kinds)
        except MessageRefused as refused:
            self.stats_.drop(refused.reason)
            return None
        self.stats_.record(type(msg).__name__.lower(), msg.sender, msg.seq, float(t_received) - msg.t_sent)
        return msg

    def readmit(self, sender: int) -> None:
        """Forget ``sender``'s sequence window (it restarted and numbers its messages from 0 again)."""
        self.window_.forget(sender)
