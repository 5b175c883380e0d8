"""Fleet messages: a versioned, compact, authenticated wire format (Chapter 7's sensing exchange).

Every message between the central controller, the robots and the camera is
one byte string::

    version (1 byte) | kind (1 byte) | body (msgpack array) | tag (32 bytes)

``tag`` is HMAC-SHA256 over everything before it, keyed by the sender's key
(each robot has its own; the camera has one too). The body always carries
the sender's id (``sender``), a sequence number (``seq``, one more per
message of that sender) and the send time (``t_sent`` [s]); the rest depends
on the kind. :func:`decode` refuses a message — and names why, for the link
statistics — before it trusts any of it: the length, the version, the kind,
the sender, the tag, the body's fields and bounds, then the sequence window
(:class:`ReplayWindow`), so a replayed or old message is dropped even with a
valid tag.

Why HMAC on every message rather than Zenoh's TLS alone: TLS protects a link
to a router, not a message; in peer mode on a lab's Wi-Fi any peer on the
network could publish on a robot's key expression. A per-robot key makes
each message prove its sender end to end, whatever the transport, and the
sequence window rejects replays, which TLS does not see across sessions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import math
from collections.abc import Mapping
from typing import Any, ClassVar

__all__ = [
    "VERSION",
    "MAX_MESSAGE_BYTES",
    "TAG_BYTES",
    "Sensing",
    "Command",
    "Heartbeat",
    "CameraPoses",
    "Wheels",
    "Echoes",
    "WorldTruth",
    "MessageRefused",
    "ReplayWindow",
    "encode",
    "decode",
    "KINDS",
]

#: The wire format's version; a message of any other version is refused.
VERSION = 1
#: Length of the HMAC-SHA256 tag [bytes].
TAG_BYTES = 32
#: Longest message accepted [bytes]: 200 robot poses of a camera frame fit with room to spare.
MAX_MESSAGE_BYTES = 16_384
#: Most readings or poses one message may carry (five sonars per robot; a camera sees at most this many).
MAX_ITEMS = 256
#: Largest sender id (16 bits).
MAX_SENDER = 65_535
#: Largest sequence number (64-bit unsigned).
MAX_SEQ = 2**64 - 1


class MessageRefused(ValueError):
    """A message :func:`decode` would not accept; ``reason`` is the counted drop reason."""

    def __init__(self, reason: str, detail: str = ""):
        self.reason = reason
        super().__init__(f"{reason}: {detail}" if detail else reason)


def _finite(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise MessageRefused("malformed", f"{name} must be a finite number")
    return float(v)


def _reading(name: str, v: Any) -> float:
    """A range reading: a finite non-negative number, or None (no echo) read as ``inf``."""
    if v is None:
        return math.inf
    r = _finite(name, v)
    if r < 0:
        raise MessageRefused("malformed", f"{name} must be >= 0")
    return r


def _integer(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise MessageRefused("malformed", f"{name} must be an integer in [{lo}, {hi}]")
    return int(v)


def _items(name: str, v: Any) -> list:
    if not isinstance(v, list | tuple) or len(v) > MAX_ITEMS:
        raise MessageRefused("malformed", f"{name} must be a list of at most {MAX_ITEMS} items")
    return list(v)


@dataclasses.dataclass(frozen=True)
class _Message:
    """Fields every message carries: ``sender`` id, sequence number ``seq``, send time ``t_sent`` [s]."""

    sender: int
    seq: int
    t_sent: float

    kind: ClassVar[int] = 0

    #: The body's fields after the common three, in wire order.
    fields: ClassVar[tuple[str, ...]] = ()

    def body(self) -> list:
        return [self.sender, self.seq, self.t_sent]

    @classmethod
    def common(cls, body: list) -> dict[str, Any]:
        if len(body) != 3 + len(cls.fields):
            raise MessageRefused("malformed", f"{cls.__name__} has {3 + len(cls.fields)} fields, got {len(body)}")
        return {"sender": _integer("sender", body[0], 0, MAX_SENDER),
                "seq": _integer("seq", body[1], 0, MAX_SEQ),
                "t_sent": _finite("t_sent", body[2])}

    @classmethod
    def named(cls, body: list) -> dict[str, Any]:
        """The kind's own fields of a checked-length body, by name."""
        return dict(zip(cls.fields, body[3:], strict=True))


@dataclasses.dataclass(frozen=True)
class Sensing(_Message):
    """A robot's readings: ``ranges`` [m] (``inf`` for no echo), encoder ``ticks`` (left, right), at ``t_measured``."""

    ranges: tuple[float, ...] = ()
    ticks: tuple[int, int] = (0, 0)
    t_measured: float = 0.0

    kind: ClassVar[int] = 1
    fields: ClassVar[tuple[str, ...]] = ("ranges", "ticks", "t_measured")

    def body(self):
        return [*super().body(), [None if math.isinf(r) else float(r) for r in self.ranges],
                [int(self.ticks[0]), int(self.ticks[1])], self.t_measured]

    @classmethod
    def from_body(cls, body):
        common, f = cls.common(body), cls.named(body)
        ranges = tuple(_reading(f"ranges[{k}]", v) for k, v in enumerate(_items("ranges", f["ranges"])))
        ticks = _items("ticks", f["ticks"])
        if len(ticks) != 2:
            raise MessageRefused("malformed", "ticks must be [left, right]")
        ticks = tuple(_integer(f"ticks[{k}]", v, -(2**63), 2**63 - 1) for k, v in enumerate(ticks))
        return cls(**common, ranges=ranges, ticks=ticks, t_measured=_finite("t_measured", f["t_measured"]))


@dataclasses.dataclass(frozen=True)
class Command(_Message):
    """The central controller's command to robot ``robot``: wheel speeds (left, right) [rad/s]."""

    robot: int = 0
    wheels: tuple[float, float] = (0.0, 0.0)

    kind: ClassVar[int] = 2
    fields: ClassVar[tuple[str, ...]] = ("robot", "wheels")

    def body(self):
        return [*super().body(), self.robot, [float(w) for w in self.wheels]]

    @classmethod
    def from_body(cls, body):
        common, f = cls.common(body), cls.named(body)
        return cls(**common, robot=_integer("robot", f["robot"], 0, MAX_SENDER), wheels=_pair("wheels", f["wheels"]))


@dataclasses.dataclass(frozen=True)
class Heartbeat(_Message):
    """A robot is alive (sent when it has nothing else to say)."""

    kind: ClassVar[int] = 3

    @classmethod
    def from_body(cls, body):
        return cls(**cls.common(body))


@dataclasses.dataclass(frozen=True)
class CameraPoses(_Message):
    """The overhead camera's poses of frame ``t_frame``: ``(robot, x, y, heading)`` [m, m, rad] each."""

    t_frame: float = 0.0
    poses: tuple[tuple[int, float, float, float], ...] = ()

    kind: ClassVar[int] = 4
    fields: ClassVar[tuple[str, ...]] = ("t_frame", "poses")

    def body(self):
        return [*super().body(), self.t_frame, [[int(r), float(x), float(y), float(h)] for r, x, y, h in self.poses]]

    @classmethod
    def from_body(cls, body):
        common, f = cls.common(body), cls.named(body)
        return cls(**common, t_frame=_finite("t_frame", f["t_frame"]), poses=_poses(f["poses"]))


def _poses(f: Any) -> tuple[tuple[int, float, float, float], ...]:
    """``[[robot, x, y, heading], ...]`` checked item by item."""
    poses = []
    for k, p in enumerate(_items("poses", f)):
        p = _items(f"poses[{k}]", p)
        if len(p) != 4:
            raise MessageRefused("malformed", f"poses[{k}] must be [robot, x, y, heading]")
        poses.append((_integer(f"poses[{k}][0]", p[0], 0, MAX_SENDER),
                      *(_finite(f"poses[{k}][{q}]", p[q]) for q in (1, 2, 3))))
    return tuple(poses)


def _pair(name: str, v: Any) -> tuple[float, float]:
    v = _items(name, v)
    if len(v) != 2:
        raise MessageRefused("malformed", f"{name} must be [left, right]")
    return _finite(f"{name}[0]", v[0]), _finite(f"{name}[1]", v[1])


@dataclasses.dataclass(frozen=True)
class Wheels(_Message):
    """A simulated robot's motors: the wheel speeds (left, right) it drives now [rad/s] (robot → world).

    On hardware the motors turn the wheels; a simulated robot tells the
    world process instead, which moves its body accordingly.
    """

    wheels: tuple[float, float] = (0.0, 0.0)

    kind: ClassVar[int] = 5
    fields: ClassVar[tuple[str, ...]] = ("wheels",)

    def body(self):
        return [*super().body(), [float(w) for w in self.wheels]]

    @classmethod
    def from_body(cls, body):
        return cls(**cls.common(body), wheels=_pair("wheels", cls.named(body)["wheels"]))


@dataclasses.dataclass(frozen=True)
class Echoes(_Message):
    """The world's answer to robot ``robot``'s sonars: the nearest echo in each beam [m] (``inf``: none).

    Distances are the physics (measured from the robot's rim, no noise, no
    range limit); the robot's HC-SR04 model turns them into readings.
    """

    robot: int = 0
    distances: tuple[float, ...] = ()
    t_world: float = 0.0

    kind: ClassVar[int] = 6
    fields: ClassVar[tuple[str, ...]] = ("robot", "distances", "t_world")

    def body(self):
        return [*super().body(), self.robot, [None if math.isinf(r) else float(r) for r in self.distances],
                self.t_world]

    @classmethod
    def from_body(cls, body):
        common, f = cls.common(body), cls.named(body)
        dist = tuple(_reading(f"distances[{k}]", v) for k, v in enumerate(_items("distances", f["distances"])))
        return cls(**common, robot=_integer("robot", f["robot"], 0, MAX_SENDER), distances=dist,
                   t_world=_finite("t_world", f["t_world"]))


@dataclasses.dataclass(frozen=True)
class WorldTruth(_Message):
    """The world process's true poses ``(robot, x, y, heading)`` [m, m, rad] at ``t_world`` (world → monitors).

    Only the central controller's monitors read it (paths, contacts,
    arrival), never its strategy; ``stopped`` lists robots whose motors
    nobody drives any more (their process is gone); ``contacts`` counts
    the robot-steps so far with a body overlapping an obstacle.
    """

    t_world: float = 0.0
    poses: tuple[tuple[int, float, float, float], ...] = ()
    stopped: tuple[int, ...] = ()
    contacts: int = 0

    kind: ClassVar[int] = 7
    fields: ClassVar[tuple[str, ...]] = ("t_world", "poses", "stopped", "contacts")

    def body(self):
        return [*super().body(), self.t_world, [[int(r), float(x), float(y), float(h)] for r, x, y, h in self.poses],
                [int(r) for r in self.stopped], int(self.contacts)]

    @classmethod
    def from_body(cls, body):
        common, f = cls.common(body), cls.named(body)
        stopped = tuple(_integer(f"stopped[{k}]", v, 0, MAX_SENDER) for k, v in enumerate(_items("stopped", f["stopped"])))
        return cls(**common, t_world=_finite("t_world", f["t_world"]), poses=_poses(f["poses"]), stopped=stopped,
                   contacts=_integer("contacts", f["contacts"], 0, MAX_SEQ))


#: Message classes by their kind byte.
KINDS: dict[int, type[_Message]] = {m.kind: m for m in (Sensing, Command, Heartbeat, CameraPoses, Wheels, Echoes,
                                                         WorldTruth)}


def _tag(key: bytes, signed: bytes) -> bytes:
    return hmac.new(key, signed, hashlib.sha256).digest()


def encode(message: _Message, key: bytes) -> bytes:
    """The wire bytes of ``message``, tagged with ``key`` (the sender's)."""
    import msgpack

    signed = bytes([VERSION, message.kind]) + msgpack.packb(message.body(), use_bin_type=True)
    out = signed + _tag(key, signed)
    if len(out) > MAX_MESSAGE_BYTES:
        raise ValueError(f"message of {len(out)} bytes exceeds MAX_MESSAGE_BYTES ({MAX_MESSAGE_BYTES})")
    return out


class ReplayWindow:
    """Per-sender anti-replay window (RFC 4303's sliding bitmap).

    A sequence number is accepted once: it must be newer than the highest
    seen minus ``size`` and not seen before. Messages reordered within the
    window still pass; replays and older messages do not.
    """

    def __init__(self, size: int = 64):
        if size < 1:
            raise ValueError("size must be >= 1")
        self.size = size
        self._top: dict[int, int] = {}
        self._seen: dict[int, int] = {}  # bit k: top - k was seen

    def check(self, sender: int, seq: int) -> bool:
        """Whether ``seq`` from ``sender`` is new (does not record it)."""
        top = self._top.get(sender)
        if top is None or seq > top:
            return True
        back = top - seq
        return back < self.size and not (self._seen[sender] >> back) & 1

    def accept(self, sender: int, seq: int) -> bool:
        """Record ``seq`` when new; False (nothing recorded) for a replay or a message too old."""
        if not self.check(sender, seq):
            return False
        top = self._top.get(sender)
        mask = (1 << self.size) - 1
        if top is None:
            self._top[sender], self._seen[sender] = seq, 1
        elif seq > top:
            self._seen[sender] = ((self._seen[sender] << (seq - top)) | 1) & mask
            self._top[sender] = seq
        else:
            self._seen[sender] |= 1 << (top - seq)
        return True

    def forget(self, sender: int) -> None:
        """Drop ``sender``'s window (a robot re-admitted after a restart starts its numbers again)."""
        self._top.pop(sender, None)
        self._seen.pop(sender, None)


def decode(data: bytes, keys: Mapping[int, bytes], window: ReplayWindow | None = None,
           kinds: tuple[int, ...] | None = None) -> _Message:
    """The message in ``data``, or :class:`MessageRefused` naming why not.

    Parameters
    ----------
    data
        Wire bytes.
    keys
        Each known sender's key; a sender not in it is ``unknown_sender``.
    window
        The receiver's :class:`ReplayWindow`; the message's ``seq`` is
        recorded in it once the message is accepted.
    kinds
        The kinds this receiver accepts (default: all).

    Reasons, checked in this order: ``oversize``, ``short``, ``version``,
    ``kind``, ``malformed`` (the body is not a msgpack array), ``unknown_sender``,
    ``bad_tag``, ``malformed`` (fields), ``replay``.
    """
    import msgpack

    if not isinstance(data, bytes | bytearray | memoryview):
        raise MessageRefused("malformed", "not bytes")
    data = bytes(data)
    if len(data) > MAX_MESSAGE_BYTES:
        raise MessageRefused("oversize", f"{len(data)} bytes")
    if len(data) < 2 + 1 + TAG_BYTES:
        raise MessageRefused("short", f"{len(data)} bytes")
    if data[0] != VERSION:
        raise MessageRefused("version", f"version {data[0]}, this receiver reads {VERSION}")
    cls = KINDS.get(data[1])
    if cls is None or (kinds is not None and data[1] not in kinds):
        raise MessageRefused("kind", f"kind {data[1]}")
    signed, tag = data[:-TAG_BYTES], data[-TAG_BYTES:]
    try:
        body = msgpack.unpackb(signed[2:], raw=False, strict_map_key=True)
    except (ValueError, TypeError, msgpack.UnpackException) as err:
        raise MessageRefused("malformed", f"body: {type(err).__name__}") from None
    if not isinstance(body, list) or not body:
        raise MessageRefused("malformed", "body is not an array")
    sender = body[0]
    key = keys.get(sender) if isinstance(sender, int) and not isinstance(sender, bool) else None
    if key is None:
        raise MessageRefused("unknown_sender", f"sender {sender!r}")
    if not hmac.compare_digest(tag, _tag(key, signed)):
        raise MessageRefused("bad_tag", f"sender {sender}")
    message = cls.from_body(body)
    if window is not None and not window.accept(message.sender, message.seq):
        raise MessageRefused("replay", f"sender {message.sender} seq {message.seq}")
    return message
