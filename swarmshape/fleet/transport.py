"""The fleet's transport: Zenoh sessions, the key expressions, and a link that sends and receives messages.

Key expressions (``<fleet>`` is the fleet's name, ``<id>`` a robot's id)::

    swarmshape/<fleet>/robot/<id>/sensing     robot → central     Sensing
    swarmshape/<fleet>/robot/<id>/heartbeat   robot → central     Heartbeat
    swarmshape/<fleet>/robot/<id>/command     central → robot     Command
    swarmshape/<fleet>/camera/poses           camera → central    CameraPoses

and, for a simulated fleet, the physics between the world process and the
robots' bodies (never faulted: it stands for motors, sound and light)::

    swarmshape/<fleet>/robot/<id>/wheels      robot → world       Wheels
    swarmshape/<fleet>/robot/<id>/echoes      world → robot       Echoes
    swarmshape/<fleet>/world/truth            world → monitors    WorldTruth

A :class:`FleetLink` owns one Zenoh session (peer mode on localhost by
default: it listens on, or connects to, explicit TCP endpoints, with
multicast scouting off), publishes messages encoded with its own key, and
queues what its subscriptions deliver in a bounded buffer; :meth:`FleetLink.poll`
decodes the queue through a :class:`~swarmshape.fleet.links.Receiver`, so
every message is authenticated, checked and counted, and a flood beyond the
buffer is dropped and counted (``overflow``) rather than held in memory.
A link may inject faults into what it sends on the fleet network
(:class:`LinkFaults`: loss, latency, jitter), delayed messages leaving from
a :class:`DelayLine` thread at their due time.
Needs the ``robots`` extra (eclipse-zenoh, msgpack).
"""

from __future__ import annotations

import heapq
import itertools
import json
import re
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Mapping

import numpy as np

from .links import Receiver
from .messages import CameraPoses, Command, Echoes, Heartbeat, Sensing, Wheels, WorldTruth, encode

__all__ = ["key_expr", "zenoh_config", "FleetLink", "LinkFaults", "DelayLine", "QUEUE_MESSAGES", "FLEET_NAME",
           "ROBOT_TOPICS"]

#: Messages a link buffers between two polls (a 250 ms cycle of 100 robots with room to spare);
#: beyond it arrivals are dropped and counted as ``overflow``.
QUEUE_MESSAGES = 4096
#: A fleet's name: a Zenoh key chunk without wildcards or separators.
FLEET_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")

#: Per-robot topics: the fleet network's, then the simulated physics'.
ROBOT_TOPICS = ("sensing", "heartbeat", "command", "wheels", "echoes")
_TOPIC = {Sensing: "sensing", Heartbeat: "heartbeat", Command: "command", Wheels: "wheels", Echoes: "echoes"}
#: Messages that cross the fleet network, where :class:`LinkFaults` apply.
FAULTED = (Sensing, Heartbeat, Command, CameraPoses)


def key_expr(fleet: str, kind: str, robot: int | str | None = None) -> str:
    """The key expression of ``kind`` in ``fleet``: one of :data:`ROBOT_TOPICS`, ``camera`` or ``truth``.

    ``robot`` is an id, or ``"*"`` for every robot (a subscription).
    """
    if not FLEET_NAME.match(fleet):
        raise ValueError(f"fleet name {fleet!r}: letters, digits, '_' and '-' only (1-64)")
    if kind == "camera":
        return f"swarmshape/{fleet}/camera/poses"
    if kind == "truth":
        return f"swarmshape/{fleet}/world/truth"
    if kind not in ROBOT_TOPICS:
        raise ValueError(f"unknown message kind {kind!r}")
    if robot is None:
        raise ValueError(f"{kind} needs a robot id (or '*')")
    return f"swarmshape/{fleet}/robot/{robot}/{kind}"


def zenoh_config(*, mode: str = "peer", listen: list[str] | None = None, connect: list[str] | None = None,
                 tls: Mapping[str, str] | None = None):
    """A ``zenoh.Config``: ``mode`` (``peer`` or ``client``), endpoints, optional TLS files, no multicast scouting.

    ``tls`` maps ``root_ca_certificate``, ``listen_certificate`` and
    ``listen_private_key`` (file paths) into Zenoh's ``transport/link/tls``
    settings; use ``tls/HOST:PORT`` endpoints with it.
    """
    import zenoh

    if mode not in ("peer", "client"):
        raise ValueError(f"mode must be peer or client, got {mode!r}")
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect:
        cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    for name, path in (tls or {}).items():
        cfg.insert_json5(f"transport/link/tls/{name}", json.dumps(str(path)))
    return cfg


class FleetLink:
    """One process's end of the fleet network: a Zenoh session, its key, its subscriptions.

    Parameters
    ----------
    fleet
        The fleet's name (the key expressions' second chunk).
    sender
        This process's sender id (a robot's id; the central controller and
        the camera have ids of their own).
    key
        This process's HMAC key (what its messages are tagged with).
    trusted
        Keys of the senders this process accepts messages from.
    config
        A ``zenoh.Config`` (:func:`zenoh_config`).
    queue
        Messages buffered between two polls.
    clock
        Seconds for the send and receive times (default ``time.time``: the
        processes of a fleet share a host clock, or synchronised ones).
    faults
        Faults injected into what this link sends on the fleet network
        (:data:`FAULTED` kinds); None: none.
    faults_to
        Faults per destination robot of the commands this link sends (the
        central controller's link to each robot), over ``faults``.
    """

    def __init__(self, fleet: str, sender: int, key: bytes, trusted: Mapping[int, bytes], config, *,
                 queue: int = QUEUE_MESSAGES, clock: Callable[[], float] = time.time,
                 faults: LinkFaults | None = None, faults_to: Mapping[int, LinkFaults | None] | None = None):
        import zenoh

        key_expr(fleet, "camera")  # checks the name
        self.fleet = fleet
        self.sender = sender
        self.key = key
        self.clock = clock
        self.receiver_ = Receiver(trusted)
        self.inbox_: deque[tuple[bytes, float]] = deque()
        self.queue = queue
        self.lock_ = threading.Lock()
        self.faults = faults
        self.faults_to = dict(faults_to or {})
        self.sent_: Counter[str] = Counter()
        self.injected_loss_ = 0
        self.delay_: DelayLine | None = None
        self.session_ = zenoh.open(config)
        self.subscribers_: list = []
        self.publishers_: dict[str, object] = {}

    # ----------------------------------------------------------------- receive
    def subscribe(self, kind: str, robot: int | str = "*") -> None:
        """Queue every message published on ``kind``'s key expression (all robots by default)."""
        ke = key_expr(self.fleet, kind, None if kind in ("camera", "truth") else robot)
        self.subscribers_.append(self.session_.declare_subscriber(ke, self._arrived))

    def _arrived(self, sample) -> None:
        data, t = sample.payload.to_bytes(), self.clock()
        with self.lock_:
            if len(self.inbox_) >= self.queue:
                self.receiver_.stats_.drop("overflow")
                return
            self.inbox_.append((data, t))

    def poll(self) -> list:
        """The messages accepted since the last poll, in arrival order (drops are counted, not returned)."""
        with self.lock_:
            batch, self.inbox_ = list(self.inbox_), deque()
        out = []
        for data, t in batch:
            msg = self.receiver_.receive(data, t)
            if msg is not None:
                out.append(msg)
        return out

    @property
    def stats(self):
        """This link's :class:`~swarmshape.fleet.links.LinkStats`."""
        return self.receiver_.stats_

    # -------------------------------------------------------------------- send
    def put_raw(self, key: str, data: bytes) -> None:
        """Publish ``data`` as it is on ``key`` (the wire, for tests of what receivers refuse)."""
        with self.lock_:  # the delay line's thread publishes too
            pub = self.publishers_.get(key)
            if pub is None:
                pub = self.publishers_[key] = self.session_.declare_publisher(key)
        pub.put(data)

    def send(self, message, key: bytes | None = None) -> bytes:
        """Tag ``message`` with this link's key and publish it on its kind's key expression; returns the bytes.

        ``key`` signs instead of the link's own (a process playing two
        senders, as the world process plays the camera).

        On the fleet network (:data:`FAULTED` kinds) the link's faults apply:
        a lost message is counted and not published, a delayed one leaves
        from the delay line at its due time.
        """
        if isinstance(message, CameraPoses):
            ke = key_expr(self.fleet, "camera")
        elif isinstance(message, WorldTruth):
            ke = key_expr(self.fleet, "truth")
        elif isinstance(message, Command | Echoes):
            ke = key_expr(self.fleet, _TOPIC[type(message)], message.robot)
        else:
            ke = key_expr(self.fleet, _TOPIC[type(message)], message.sender)
        data = encode(message, self.key if key is None else key)
        self.sent_[type(message).__name__.lower()] += 1
        delay = 0.0
        faults = self.faults_to.get(message.robot, self.faults) if isinstance(message, Command) else self.faults
        if faults is not None and isinstance(message, FAULTED):
            delay = faults.draw()
            if delay is None:
                self.injected_loss_ += 1
                return data
        if delay > 0:
            if self.delay_ is None:
                self.delay_ = DelayLine(self.put_raw)
            self.delay_.put(delay, ke, data)
        else:
            self.put_raw(ke, data)
        return data

    def sent_summary(self) -> dict:
        """What this link sent per kind and how many of its messages the injected faults lost."""
        return {"sent": dict(self.sent_), "injected_loss": self.injected_loss_}

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self.session_ is None:
            return
        if self.delay_ is not None:
            self.delay_.close()
        for sub in self.subscribers_:
            sub.undeclare()
        for pub in self.publishers_.values():
            pub.undeclare()
        self.session_.close()
        self.session_ = None

    def __enter__(self) -> FleetLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LinkFaults:
    """Faults a link injects into what it sends: loss, latency and jitter.

    Parameters
    ----------
    loss
        Probability that a message is lost.
    latency, jitter
        A message arrives ``latency + U(-jitter, jitter)`` (at least 0) after
        it was sent [s of fleet time].
    rng
        Random generator (the fleet's seed makes the draws repeatable).
    time_scale
        Fleet seconds per wall second (a simulated fleet may run faster
        than real time); delays are divided by it.
    """

    def __init__(self, *, loss: float = 0.0, latency: float = 0.0, jitter: float = 0.0,
                 rng: np.random.Generator | None = None, time_scale: float = 1.0):
        self.loss = loss
        self.latency = latency
        self.jitter = jitter
        self.rng = rng if rng is not None else np.random.default_rng()
        self.time_scale = time_scale

    @property
    def active(self) -> bool:
        return self.loss > 0 or self.latency > 0 or self.jitter > 0

    def draw(self) -> float | None:
        """None when the message is lost, else its delay [wall s]."""
        if self.loss > 0 and self.rng.random() < self.loss:
            return None
        d = self.latency + (self.jitter * (2.0 * self.rng.random() - 1.0) if self.jitter > 0 else 0.0)
        return max(0.0, d) / self.time_scale


class DelayLine:
    """A thread that hands each queued ``(key, data)`` to ``put`` when its delay has passed.

    Bounded like a link's inbox: beyond ``capacity`` waiting messages a new
    one is dropped and counted in ``overflow``.
    """

    def __init__(self, put: Callable[[str, bytes], None], capacity: int = QUEUE_MESSAGES):
        self.put_fn = put
        self.capacity = capacity
        self.overflow = 0
        self.heap_: list = []
        self.order_ = itertools.count()
        self.cond_ = threading.Condition()
        self.closed_ = False
        self.thread_ = threading.Thread(target=self._run, name="swarmshape-delay-line", daemon=True)
        self.thread_.start()

    def put(self, delay: float, key: str, data: bytes) -> None:
        """Send ``data`` on ``key`` ``delay`` seconds from now."""
        with self.cond_:
            if len(self.heap_) >= self.capacity:
                self.overflow += 1
                return
            heapq.heappush(self.heap_, (time.monotonic() + delay, next(self.order_), key, data))
            self.cond_.notify()

    def _run(self) -> None:
        while True:
            with self.cond_:
                while not self.closed_ and (not self.heap_ or self.heap_[0][0] > time.monotonic()):
                    wait = None if not self.heap_ else max(0.0, self.heap_[0][0] - time.monotonic())
                    self.cond_.wait(wait)
                if self.closed_:
                    return
                _, _, key, data = heapq.heappop(self.heap_)
            self.put_fn(key, data)

    def close(self) -> None:
        """Stop the thread; messages still waiting are not sent."""
        with self.cond_:
            self.closed_ = True
            self.cond_.notify()
        self.thread_.join(timeout=1.0)
