"""Link faults: loss and delay draws, the delay line's timing, the fleet file's per-robot faults."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from swarmshape.fleet.config import parse_fleet
from swarmshape.fleet.transport import DelayLine, LinkFaults

KEY = "ab" * 16


def test_loss_and_latency_draws_follow_their_parameters():
    f = LinkFaults(loss=0.1, latency=0.1, jitter=0.02, rng=np.random.default_rng(1), time_scale=2.0)
    draws = [f.draw() for _ in range(20_000)]
    lost = sum(d is None for d in draws) / len(draws)
    delays = np.array([d for d in draws if d is not None])
    assert 0.09 < lost < 0.11
    assert np.all((delays >= 0.04 - 1e-12) & (delays <= 0.06 + 1e-12))  # (0.1 ± 0.02) / 2 wall seconds
    assert abs(delays.mean() - 0.05) < 1e-3
    assert LinkFaults().draw() == 0.0


def test_the_delay_line_sends_in_due_order_and_never_early():
    got, lock = [], threading.Lock()

    def put(key, data):
        with lock:
            got.append((key, data, time.monotonic()))

    line = DelayLine(put)
    t0 = time.monotonic()
    line.put(0.15, "b", b"2")
    line.put(0.05, "a", b"1")
    time.sleep(0.4)
    line.close()
    assert [k for k, _, _ in got] == ["a", "b"]
    assert got[0][2] - t0 >= 0.05 and got[1][2] - t0 >= 0.15


def test_the_delay_line_is_bounded():
    line = DelayLine(lambda k, d: None, capacity=3)
    for _ in range(5):
        line.put(10.0, "k", b"x")
    line.close()
    assert line.overflow == 2


def _fleet(**over):
    data = {"fleet": "lab", "central": {"id": 0, "key": KEY},
            "robots": [{"id": 1, "key": KEY}, {"id": 2, "key": KEY, "faults": {"loss": 0.5}}],
            "faults": {"latency": 0.1}}
    data.update(over)
    return parse_fleet(data)


def test_a_robot_may_have_faults_of_its_own():
    fleet = _fleet()
    assert fleet.faults_for(1).latency == 0.1 and fleet.faults_for(1).loss == 0.0
    assert fleet.faults_for(2).loss == 0.5 and fleet.faults_for(2).latency == 0.0


@pytest.mark.parametrize("over, line", [
    ({"world": {"id": 1, "key": KEY}}, "ids must be distinct"),
    ({"camera": {"id": 9, "key": KEY, "rate": 0}}, "camera.rate"),
    ({"faults": {"loss": 1.0}}, "faults.loss"),
])
def test_bad_world_camera_and_faults_are_refused_by_name(over, line):
    from swarmshape.errors import ScenarioError

    with pytest.raises(ScenarioError) as err:
        _fleet(**over)
    assert any(line in p for p in err.value.problems)
