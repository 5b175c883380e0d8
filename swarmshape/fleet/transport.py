"""The fleet's transport: Zenoh sessions, the key expressions, and a link that sends and receives messages.

Key expressions (``<fleet>`` is the fleet's name, ``<id>`` a robot's id)::

    swarmshape/<fleet>/robot/<id>/sensing     robot → central     Sensing
    swarmshape/<fleet>/robot/<id>/heartbeat   robot → central     Heartbeat
    swarmshape/<fleet>/robot/<id>/command     central → robot     Command
    swarmshape/<fleet>/camera/poses           camera → central    CameraPoses

A :class:`FleetLink` owns one Zenoh session (peer mode on localhost by
default: it listens on, or connects to, explicit TCP endpoints, with
multicast scouting off), publishes messages encoded with its own key, and
queues what its subscriptions deliver in a bounded buffer; :meth:`FleetLink.poll`
decodes the queue through a :class:`~swarmshape.fleet.links.Receiver`, so
every message is authenticated, checked and counted, and a flood beyond the
buffer is dropped and counted (``overflow``) rather than held in memory.
Needs the ``robots`` extra (eclipse-zenoh, msgpack).
"""

from __future__ import annotations

import json
import re
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping

from .links import Receiver
from .messages import CameraPoses, Command, Heartbeat, Sensing, encode

__all__ = ["key_expr", "zenoh_config", "FleetLink", "QUEUE_MESSAGES", "FLEET_NAME"]

#: Messages a link buffers between two polls (a 250 ms cycle of 100 robots with room to spare);
#: beyond it arrivals are dropped and counted as ``overflow``.
QUEUE_MESSAGES = 4096
#: A fleet's name: a Zenoh key chunk without wildcards or separators.
FLEET_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")

_TOPIC = {Sensing: "sensing", Heartbeat: "heartbeat", Command: "command"}


def key_expr(fleet: str, kind: str, robot: int | str | None = None) -> str:
    """The key expression of ``kind`` (``sensing``, ``heartbeat``, ``command``, ``camera``) in ``fleet``.

    ``robot`` is an id, or ``"*"`` for every robot (a subscription).
    """
    if not FLEET_NAME.match(fleet):
        raise ValueError(f"fleet name {fleet!r}: letters, digits, '_' and '-' only (1-64)")
    if kind == "camera":
        return f"swarmshape/{fleet}/camera/poses"
    if kind not in ("sensing", "heartbeat", "command"):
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
    """

    def __init__(self, fleet: str, sender: int, key: bytes, trusted: Mapping[int, bytes], config, *,
                 queue: int = QUEUE_MESSAGES, clock: Callable[[], float] = time.time):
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
        self.session_ = zenoh.open(config)
        self.subscribers_: list = []
        self.publishers_: dict[str, object] = {}

    # ----------------------------------------------------------------- receive
    def subscribe(self, kind: str, robot: int | str = "*") -> None:
        """Queue every message published on ``kind``'s key expression (all robots by default)."""
        ke = key_expr(self.fleet, kind, None if kind == "camera" else robot)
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
        pub = self.publishers_.get(key)
        if pub is None:
            pub = self.publishers_[key] = self.session_.declare_publisher(key)
        pub.put(data)

    def send(self, message) -> bytes:
        """Tag ``message`` with this link's key and publish it on its kind's key expression; returns the bytes."""
        if isinstance(message, CameraPoses):
            ke = key_expr(self.fleet, "camera")
        elif isinstance(message, Command):
            ke = key_expr(self.fleet, "command", message.robot)
        else:
            ke = key_expr(self.fleet, _TOPIC[type(message)], message.sender)
        data = encode(message, self.key)
        self.put_raw(ke, data)
        return data

    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self.session_ is None:
            return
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
