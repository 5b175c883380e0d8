"""The fleet's transport over real Zenoh sessions on localhost: delivery, authentication, drops counted."""

from __future__ import annotations

import socket
import time

import pytest

pytest.importorskip("zenoh")
pytest.importorskip("msgpack")

from swarmshape.fleet import Command, Sensing, encode  # noqa: E402
from swarmshape.fleet.transport import FleetLink, key_expr, zenoh_config  # noqa: E402

CENTRAL, ROBOT, STRANGER = 0, 3, 4
KEYS = {CENTRAL: b"central-key", ROBOT: b"robot-3-key"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def links():
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    central = FleetLink("lab", CENTRAL, KEYS[CENTRAL], {ROBOT: KEYS[ROBOT]}, zenoh_config(listen=[endpoint]))
    robot = FleetLink("lab", ROBOT, KEYS[ROBOT], {CENTRAL: KEYS[CENTRAL]}, zenoh_config(connect=[endpoint]))
    central.subscribe("sensing")
    robot.subscribe("command", ROBOT)
    yield central, robot
    robot.close()
    central.close()


def _until(link, count, timeout=5.0):
    got, t0 = [], time.monotonic()
    while len(got) < count and time.monotonic() - t0 < timeout:
        got += link.poll()
        time.sleep(0.02)
    return got


def _sensing(seq):
    return Sensing(sender=ROBOT, seq=seq, t_sent=time.time(), ranges=(0.5, 1.0, float("inf"), 2.0, 0.3),
                   ticks=(10 * seq, 10 * seq), t_measured=time.time())


def test_key_expressions():
    assert key_expr("lab", "sensing", 3) == "swarmshape/lab/robot/3/sensing"
    assert key_expr("lab", "command", "*") == "swarmshape/lab/robot/*/command"
    assert key_expr("lab", "camera") == "swarmshape/lab/camera/poses"
    with pytest.raises(ValueError, match="fleet name"):
        key_expr("lab/*", "sensing", 3)


def _connect(central, robot, timeout=10.0) -> tuple[list, int]:
    """Send sensing until one arrives (the first puts may precede the route's set-up); (received, next seq)."""
    deadline, got, seq = time.monotonic() + timeout, [], 0
    while not got and time.monotonic() < deadline:
        robot.send(_sensing(seq))
        seq += 1
        time.sleep(0.05)
        got = central.poll()
    return got, seq


def test_sensing_and_commands_cross_the_network(links):
    central, robot = links
    got, seq = _connect(central, robot)
    assert got and got[0].sender == ROBOT and got[0].ranges[2] == float("inf")
    for k in range(seq, seq + 5):
        robot.send(_sensing(k))
    assert [m.seq for m in _until(central, 5)] == list(range(seq, seq + 5))
    central.send(Command(sender=CENTRAL, seq=0, t_sent=time.time(), robot=ROBOT, wheels=(2.0, 2.5)))
    cmd = _until(robot, 1)
    assert cmd and cmd[0].wheels == (2.0, 2.5)
    assert central.stats.summary()["latency_p99_ms"] < 1000.0


def test_forged_replayed_and_garbled_messages_are_counted_not_delivered(links):
    central, robot = links
    assert _connect(central, robot)[0]
    ke = key_expr("lab", "sensing", ROBOT)
    replay = robot.send(_sensing(100))
    robot.put_raw(ke, replay)  # the same bytes again
    robot.put_raw(ke, encode(_sensing(101), b"a guessed key"))
    robot.put_raw(ke, encode(Sensing(sender=STRANGER, seq=0, t_sent=0.0), b"stranger"))
    robot.put_raw(ke, b"\x02" + replay[1:])  # another version
    robot.put_raw(ke, b"noise")
    time.sleep(0.5)
    got = _until(central, 1)
    assert [m.seq for m in got] == [100]
    dropped = central.stats.summary()["dropped"]
    assert dropped == {"replay": 1, "bad_tag": 1, "unknown_sender": 1, "version": 1, "short": 1}


def test_a_flood_beyond_the_buffer_is_dropped_and_counted():
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    with FleetLink("lab", CENTRAL, KEYS[CENTRAL], {ROBOT: KEYS[ROBOT]}, zenoh_config(listen=[endpoint]),
                   queue=8) as central, \
            FleetLink("lab", ROBOT, KEYS[ROBOT], {}, zenoh_config(connect=[endpoint])) as robot:
        central.subscribe("sensing")
        assert _connect(central, robot)[0]
        for k in range(1000, 1040):
            robot.send(_sensing(k))
        deadline = time.monotonic() + 5.0
        while central.stats.dropped["overflow"] < 32 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(central.poll()) == 8  # the buffer's worth; the rest counted, not held
        assert central.stats.dropped["overflow"] == 32


def test_the_config_takes_router_endpoints_and_tls_files():
    import zenoh

    cfg = zenoh_config(mode="client", connect=["tls/localhost:7447"],
                       tls={"root_ca_certificate": "ca.pem", "listen_certificate": "c.pem",
                            "listen_private_key": "k.pem"})
    assert isinstance(cfg, zenoh.Config)
    with pytest.raises(ValueError, match="mode"):
        zenoh_config(mode="router")
    with pytest.raises(Exception, match="unknown key"):
        zenoh_config(tls={"colour": "x"})
