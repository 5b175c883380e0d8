"""The fleet's wire format: round trips, authentication, the replay window, drops counted by reason."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("msgpack")

from swarmshape.fleet import (  # noqa: E402
    MAX_MESSAGE_BYTES,
    CameraPoses,
    Command,
    Echoes,
    Heartbeat,
    MessageRefused,
    Receiver,
    ReplayWindow,
    Sensing,
    Wheels,
    WorldTruth,
    decode,
    encode,
)

KEYS = {3: b"robot-3-key", 7: b"robot-7-key", 900: b"camera-key"}


def _sensing(seq=0, sender=3):
    return Sensing(sender=sender, seq=seq, t_sent=1.25, ranges=(0.3, math.inf, 2.5, 0.02, 4.0),
                   ticks=(120, -35), t_measured=1.2)


@pytest.mark.parametrize("message", [
    _sensing(),
    Command(sender=0, seq=5, t_sent=2.0, robot=7, wheels=(3.5, -1.0)),
    Heartbeat(sender=7, seq=9, t_sent=3.0),
    CameraPoses(sender=900, seq=1, t_sent=4.0, t_frame=3.98, poses=((3, 1.2, 0.8, 0.5), (7, 2.0, 1.1, -3.0))),
    Wheels(sender=3, seq=4, t_sent=5.0, wheels=(2.5, -2.5)),
    Echoes(sender=900, seq=2, t_sent=6.0, robot=3, distances=(0.4, math.inf, 1.25, 3.9, 0.05), t_world=5.95),
    WorldTruth(sender=900, seq=3, t_sent=7.0, t_world=6.9, poses=((3, 1.0, 2.0, 0.1),), stopped=(7,), contacts=4),
])
def test_every_kind_survives_the_wire(message):
    keys = {**KEYS, 0: b"central-key"}
    assert decode(encode(message, keys[message.sender]), keys) == message


def test_the_wire_is_compact():
    assert len(encode(_sensing(), KEYS[3])) < 120  # five ranges, two tick counts, three times and a 32-byte tag


def _refused(data, keys=KEYS, window=None) -> str:
    with pytest.raises(MessageRefused) as err:
        decode(data, keys, window)
    return err.value.reason


def test_a_message_changed_on_the_way_or_tagged_with_another_key_is_refused():
    data = bytearray(encode(_sensing(), KEYS[3]))
    data[-1] ^= 0x01  # the tag
    assert _refused(bytes(data)) == "bad_tag"
    data = bytearray(encode(_sensing(), KEYS[3]))
    data[-40] ^= 0x01  # the body's last reading
    assert _refused(bytes(data)) == "bad_tag"
    assert _refused(encode(_sensing(), b"not-robot-3s-key")) == "bad_tag"
    assert _refused(encode(_sensing(sender=4), b"whatever")) == "unknown_sender"


def test_another_version_or_kind_and_odd_lengths_are_refused_by_name():
    data = encode(_sensing(), KEYS[3])
    assert _refused(bytes([2]) + data[1:]) == "version"
    assert _refused(data[:1] + bytes([99]) + data[2:]) == "kind"
    assert _refused(data[:20]) == "short"
    assert _refused(b"\x01" * (MAX_MESSAGE_BYTES + 1)) == "oversize"


def test_a_well_tagged_body_with_bad_fields_is_malformed():
    import hashlib
    import hmac

    import msgpack

    for body in ([3, 0, float("nan"), [], [0, 0], 0.0],  # t_sent not finite
                 [3, -1, 0.0, [], [0, 0], 0.0],  # a negative sequence number
                 [3, 0, 0.0, [-1.0], [0, 0], 0.0],  # a negative range
                 [3, 0, 0.0, [1.0], [0], 0.0],  # one wheel's ticks
                 [3, 0, 0.0, [0.5] * 300, [0, 0], 0.0],  # too many readings
                 [3, 0, 0.0, [1.0], [0, 0]]):  # a field missing
        signed = bytes([1, 1]) + msgpack.packb(body)
        assert _refused(signed + hmac.new(KEYS[3], signed, hashlib.sha256).digest()) == "malformed"


def test_a_replayed_or_old_message_is_dropped_a_reordered_one_is_not():
    window = ReplayWindow(size=8)
    assert isinstance(decode(encode(_sensing(seq=10), KEYS[3]), KEYS, window), Sensing)
    assert _refused(encode(_sensing(seq=10), KEYS[3]), window=window) == "replay"
    assert decode(encode(_sensing(seq=12), KEYS[3]), KEYS, window).seq == 12
    assert decode(encode(_sensing(seq=11), KEYS[3]), KEYS, window).seq == 11  # late, inside the window
    assert _refused(encode(_sensing(seq=2), KEYS[3]), window=window) == "replay"  # older than the window
    assert decode(encode(_sensing(seq=2, sender=7), KEYS[7]), KEYS, window).seq == 2  # each sender its own
    window.forget(3)
    assert decode(encode(_sensing(seq=0), KEYS[3]), KEYS, window).seq == 0  # re-admitted after a restart


def test_the_receiver_counts_what_it_drops_and_what_was_lost():
    rx = Receiver(KEYS)
    for seq in (0, 1, 2, 5):  # 3 and 4 never arrive
        assert rx.receive(encode(_sensing(seq=seq), KEYS[3]), t_received=1.25 + 0.01 * (seq + 1)) is not None
    assert rx.receive(encode(_sensing(seq=5), KEYS[3]), 2.0) is None
    assert rx.receive(b"garbage", 2.0) is None
    assert rx.receive(encode(_sensing(sender=4), b"k"), 2.0) is None
    s = rx.stats_.summary()
    assert s["messages"] == 4 and s["accepted"] == {"sensing": 4}
    assert s["dropped"] == {"replay": 1, "short": 1, "unknown_sender": 1}
    assert s["lost"] == 2
    assert s["latency_p50_ms"] == pytest.approx(25.0) and s["latency_p99_ms"] <= 60.0 + 1e-9


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_no_bytes_make_the_receiver_raise(data):
    rx = Receiver(KEYS)
    assert rx.receive(data, 0.0) is None
    assert sum(rx.stats_.dropped.values()) == 1


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 200), st.integers(0, 255))
def test_any_flipped_byte_is_refused(position, value):
    data = bytearray(encode(_sensing(), KEYS[3]))
    position %= len(data)
    if data[position] == value:
        return
    data[position] = value
    rx = Receiver(KEYS)
    assert rx.receive(bytes(data), 0.0) is None
