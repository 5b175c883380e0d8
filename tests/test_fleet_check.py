"""``swarmshape fleet check``: the pre-flight of answers, sonars and motors, on a simulated fleet and on mock pins."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from swarmshape.cli import main
from swarmshape.fleet.check import (
    PreFlight,
    expected_ticks,
    expected_turn,
    judge_sonars,
    judge_turn,
    judge_wheel,
)
from swarmshape.fleet.sonpi import HCSR04


# ----------------------------------------------------------------------------- the judgements
def test_sonar_readings_in_range_or_silent_pass_and_nan_or_out_of_range_fail():
    s = HCSR04()
    ok, text, warn = judge_sonars(np.array([[0.5, np.inf, 1.2, 0.03, 3.9]]), s)
    assert ok and "0.50 - 1.20" in text and not warn
    ok, _, warn = judge_sonars(np.full((3, 5), np.inf), s)
    assert ok and "no sonar heard an echo" in warn[0]
    ok, text, _ = judge_sonars(np.array([[0.5, np.nan, 1.0, 1.0, 1.0], [0.5, 1.0, 1.0, 9.0, 1.0]]), s)
    assert not ok and "[1, 3]" in text
    ok, text, _ = judge_sonars(np.empty((0, 0)), s)
    assert not ok and "heartbeats only" in text


def test_a_wheel_passes_when_it_counts_the_commanded_way_by_about_the_commanded_ticks():
    n = expected_ticks(3.0, 1.0, 80)
    assert n == pytest.approx(3.0 / (2 * math.pi) * 80)
    assert judge_wheel(0.9 * n, n) and judge_wheel(-1.3 * n, -n)
    assert not judge_wheel(-n, n)  # the wrong way: motor or encoder wired backwards
    assert not judge_wheel(0, n) and not judge_wheel(0.3 * n, n) and not judge_wheel(2 * n, n)
    a = expected_turn(3.0, 1.0, 0.0325, 0.12)
    assert a == pytest.approx(2 * 3.0 * 0.0325 / 0.12)
    assert judge_turn(0.8 * a, a) and not judge_turn(-a, a)


# ----------------------------------------------------------------------------- a simulated fleet
def test_fleet_check_on_a_simulated_fleet_finds_every_robot_ready(capsys):
    status = main(["fleet", "check", "--simulated", "ch7-case1-open"])
    out = capsys.readouterr().out
    assert status == 0, out
    lines = [ln for ln in out.splitlines() if ln.startswith("robot ")]
    assert len(lines) == 3 and all(": ready:" in ln for ln in lines)
    assert "camera ok" in lines[0] and "motors ok" in lines[0] and "sonars ok" in lines[0]
    assert out.rstrip().endswith("fleet check: 3/3 robots ready")


def test_fleet_check_without_a_fleet_file_says_so(capsys):
    assert main(["fleet", "check"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--fleet:")


@pytest.mark.parametrize("args, field", [(["--spin-speed", "50"], "--spin-speed"),
                                         (["--spin-time", "9"], "--spin-time"),
                                         (["--spin-time", "4"], "--spin-time"),  # a turn past 144°
                                         (["--listen", "0"], "--listen")])
def test_fleet_check_rejects_a_spin_the_robots_cannot_or_should_not_do(tmp_path, capsys, args, field):
    from swarmshape.fleet.launch import simulated_fleet, write_fleet_file

    path = write_fleet_file(simulated_fleet(2), tmp_path / "fleet.yaml")
    assert main(["fleet", "check", "--fleet", str(path), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]


# ----------------------------------------------------------------------------- robots on gpiozero's mock pins
gpiozero = pytest.importorskip("gpiozero")
zenoh = pytest.importorskip("zenoh")
from gpiozero.pins.mock import MockFactory, MockPWMPin, MockTriggerPin  # noqa: E402

from swarmshape.fleet.clock import FleetClock  # noqa: E402
from swarmshape.fleet.config import parse_fleet  # noqa: E402
from swarmshape.fleet.hardware import GpioEncoders, GpioSonars, GpioWheels, HardwareBody  # noqa: E402
from swarmshape.fleet.launch import free_port, open_link  # noqa: E402
from swarmshape.fleet.robot import RobotNode  # noqa: E402

SONARS = ((23, 24), (25, 8), (7, 9), (11, 14), (15, 18))
MOTORS = ({"forward": 5, "backward": 6, "enable": 13}, {"forward": 19, "backward": 26, "enable": 12})
ENCODERS = ((17, 27), (22, 16))
MAX_WHEEL = 10.0
TICKS = 80


class MockWheel(threading.Thread):
    """A wheel on mock pins: turns at its motor's PWM (± forward − backward) × the top speed, and drives an
    encoder's quadrature pins one cycle per tick it rolls."""

    def __init__(self, factory_pwm, motor: dict, factory, encoder: tuple[int, int], stop: threading.Event):
        super().__init__(daemon=True)
        self.fwd, self.bwd = factory_pwm.pin(motor["forward"]), factory_pwm.pin(motor["backward"])
        self.a, self.b = factory.pin(encoder[0]), factory.pin(encoder[1])
        self.stop = stop
        self.angle = 0.0

    def run(self):
        per_tick = 2 * math.pi / TICKS
        last, done = time.monotonic(), 0
        while not self.stop.is_set():
            time.sleep(0.002)
            now = time.monotonic()
            self.angle += (self.fwd.state - self.bwd.state) * MAX_WHEEL * (now - last)
            last = now
            while int(self.angle // per_tick) > done:
                self._cycle(True)
                done += 1
            while int(self.angle // per_tick) < done:
                self._cycle(False)
                done -= 1

    def _cycle(self, forward: bool):
        seq = ((1, 0), (1, 1), (0, 1), (0, 0)) if forward else ((0, 1), (1, 1), (1, 0), (0, 0))
        for va, vb in seq:
            (self.a.drive_high if va else self.a.drive_low)()
            (self.b.drive_high if vb else self.b.drive_low)()


def _mock_body(stop: threading.Event, swapped: bool) -> tuple[HardwareBody, list[MockWheel]]:
    """A SonPI on mock pins whose wheels turn its encoders (``swapped``: each encoder on the other wheel)."""
    factory, pwm = MockFactory(), MockFactory(pin_class=MockPWMPin)
    for trig, echo in SONARS:
        factory.pin(trig, pin_class=MockTriggerPin, echo_pin=factory.pin(echo), echo_time=0.003)  # 0.51 m
    body = HardwareBody(sonars=GpioSonars(list(SONARS), pin_factory=factory),
                        wheels=GpioWheels(*MOTORS, max_wheel_speed=MAX_WHEEL, pin_factory=pwm),
                        encoders=GpioEncoders(*ENCODERS, pin_factory=factory))
    enc = ENCODERS[::-1] if swapped else ENCODERS
    wheels = [MockWheel(pwm, m, factory, e, stop) for m, e in zip(MOTORS, enc, strict=True)]
    return body, wheels


@pytest.mark.filterwarnings("ignore::gpiozero.PWMSoftwareFallback")
# gpiozero's DistanceSensor.close can race its own sampling thread ("fill"), which then reads a closed trigger
@pytest.mark.filterwarnings(r"ignore:Exception in thread .*\(fill\):pytest.PytestUnhandledThreadExceptionWarning")
def test_fleet_check_finds_swapped_encoders_and_a_robot_that_does_not_answer(capsys):
    key = "00112233445566778899aabbccddeeff"
    fleet = parse_fleet({"fleet": "bench", "network": {"listen": [f"tcp/127.0.0.1:{free_port()}"]},
                         "central": {"id": 0, "key": key},
                         "robots": [{"id": i, "key": key * (i + 1)} for i in (1, 2, 3)]})
    keys = fleet.keys()
    clock = FleetClock(1.0)
    stop = threading.Event()
    central = open_link(fleet, keys, "central", clock=clock)
    nodes, parts = [], []
    try:
        for rid, swapped in ((1, False), (2, True)):  # robot 3 is never started
            body, wheels = _mock_body(stop, swapped)
            link = open_link(fleet, keys, "robot", robot=rid, clock=clock)
            node = RobotNode(fleet.robot(rid), fleet, body=body, link=link, clock=clock,
                             rng=np.random.default_rng(rid))
            parts.append((body, link))
            nodes += [*wheels, threading.Thread(target=node.run, args=(lambda: not stop.is_set(),), daemon=True)]
            for t in nodes[-3:]:
                t.start()
        checks = PreFlight(fleet, link=central, start_timeout=8.0).run()
    finally:
        stop.set()
        for t in nodes:  # the wheels and the nodes stop before their pins close
            t.join(timeout=5)
        for body, link in parts:
            link.close()
            body.close()
        central.close()
    one, two, three = checks
    assert one.ready, one.line()
    assert one.sonars_ok and not one.warnings  # five echoes of about 0.5 m (the mock's timing varies with load)
    assert one.camera == "no camera"  # the fleet file has none
    assert two.answers and two.sonars_ok and not two.motors_ok and not two.ready, two.line()
    assert "FAILED" in two.motors
    assert not three.answers and three.line() == "robot 3: NOT READY: did not answer"
