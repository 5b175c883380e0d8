"""SonPI hardware drivers on gpiozero's mock pins: sonar echoes, motor PWM and direction, encoder ticks, wiring."""

from __future__ import annotations

import time

import numpy as np
import pytest

from swarmshape.cli import main
from swarmshape.errors import ScenarioError
from swarmshape.fleet.config import parse_fleet
from swarmshape.fleet.hardware import (
    GpioEncoders,
    GpioSonars,
    GpioWheels,
    HardwareBody,
    decode_sonar_block,
    motor_values,
)

gpiozero = pytest.importorskip("gpiozero")
from gpiozero.pins.mock import MockFactory, MockPWMPin, MockTriggerPin  # noqa: E402

#: Speed of sound the HC-SR04 conversion uses [m/s] (gpiozero's default).
SOUND = 343.26
KEY = "00112233445566778899aabbccddeeff"

WIRING = {
    "sonars": [{"trigger": 23, "echo": 24}, {"trigger": 25, "echo": 8}, {"trigger": 7, "echo": 9},
               {"trigger": 11, "echo": 14}, {"trigger": 15, "echo": 18}],
    "left_motor": {"forward": 5, "backward": 6, "enable": 13},
    "right_motor": {"forward": 19, "backward": 26, "enable": 12},
    "left_encoder": {"a": 17, "b": 27},
    "right_encoder": {"a": 22, "b": 16},
}


def _fleet(hardware: dict | None = WIRING) -> dict:
    robot = {"id": 1, "key": KEY}
    if hardware is not None:
        robot["hardware"] = hardware
    return {"fleet": "lab", "central": {"id": 0, "key": KEY}, "robots": [robot]}


# ----------------------------------------------------------------------------- pure conversions
def test_an_i2c_sonar_block_decodes_to_metres_with_no_echo_as_inf():
    words = np.array([250, 0, 1234, 0xFFFF, 40], dtype="<u2")
    assert np.allclose(decode_sonar_block(words.tobytes(), 5, "mm"), [0.25, np.inf, 1.234, np.inf, 0.04])
    assert np.allclose(decode_sonar_block(list(words.tobytes()), 5, "cm")[[0, 2]], [2.5, 12.34])
    with pytest.raises(ValueError, match="need 10"):
        decode_sonar_block(words.tobytes()[:8], 5)


def test_motor_values_scale_clip_and_leave_the_dead_band_undriven():
    assert np.allclose(motor_values([5.0, -10.0], 10.0), [0.5, -1.0])
    assert np.allclose(motor_values([20.0, -20.0], 10.0), [1.0, -1.0])  # clipped
    assert np.allclose(motor_values([5.0, 5.0], 10.0, gain=(1.0, 1.2)), [0.5, 0.6])  # calibrated right wheel
    assert np.allclose(motor_values([0.5, -1.5], 10.0, dead_band=0.1), [0.0, -0.15])


# ----------------------------------------------------------------------------- devices on mock pins
def _sonar(echo_time: float, max_distance: float = 2.0):
    factory = MockFactory()
    echo = factory.pin(24)
    factory.pin(23, pin_class=MockTriggerPin, echo_pin=echo, echo_time=echo_time)
    return GpioSonars([(23, 24)], max_distance=max_distance, pin_factory=factory)


def _least_reading(read, timeout: float = 3.0, reads: int = 15) -> np.ndarray:
    """The least of ``reads`` successive readings (each sonar) once every sonar has read.

    The mock's echo is a thread's sleep: a loaded machine can only lengthen
    it, and the least of several pings is the one that was on time.
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end and not np.all(np.asarray(read()) != 0.0):
        time.sleep(0.02)
    got = []
    for _ in range(reads):
        got.append(np.asarray(read(), dtype=float))
        time.sleep(0.03)
    return np.min(got, axis=0)


def _first_reading(sonars, timeout: float = 3.0) -> float:
    return float(_least_reading(sonars.readings, timeout)[0])


@pytest.mark.filterwarnings("ignore::gpiozero.PWMSoftwareFallback")
def test_an_echo_pulse_becomes_the_distance_it_travelled():
    echo_time = 0.006  # a 6 ms echo: 1.03 m there and back at the speed of sound
    sonars = _sonar(echo_time)
    try:
        d = _first_reading(sonars)
    finally:
        sonars.close()
    expected = echo_time * SOUND / 2
    # the mock's echo lasts at least echo_time (a sleep); a loaded machine only lengthens it
    assert expected - 0.02 <= d <= expected + 0.3


@pytest.mark.filterwarnings("ignore::gpiozero.PWMSoftwareFallback")
def test_an_echo_beyond_the_sonars_range_is_no_reading():
    sonars = _sonar(echo_time=0.02, max_distance=1.0)  # 3.4 m away, the sensor reads up to 1 m
    try:
        time.sleep(0.3)
        assert np.isinf(sonars.readings()[0])
    finally:
        sonars.close()


def test_a_wheel_speed_command_sets_each_motors_pwm_and_direction():
    factory = MockFactory(pin_class=MockPWMPin)
    wheels = GpioWheels({"forward": 5, "backward": 6, "enable": 13}, {"phase": 19, "enable": 26},
                        max_wheel_speed=10.0, dead_band=0.05, pin_factory=factory)
    pin = factory.pin
    try:
        assert np.allclose(wheels.drive([5.0, -8.0]), [0.5, -0.8])
        assert pin(5).state == pytest.approx(0.5) and pin(6).state == 0 and pin(13).state == 1  # left forward
        assert pin(19).state == 1 and pin(26).state == pytest.approx(0.8)  # right: phase = reverse, PWM on enable
        wheels.drive([-2.0, 0.2])
        assert pin(5).state == 0 and pin(6).state == pytest.approx(0.2)  # left backward
        assert pin(26).state == 0  # inside the dead band: the right motor is not driven
        wheels.stop()
        assert pin(5).state == 0 and pin(6).state == 0
    finally:
        wheels.close()


def _turn(a, b, cycles: int, forward: bool = True) -> None:
    """Drive an encoder's A/B pins through ``cycles`` quadrature cycles (A leads B going forward)."""
    seq = ((1, 0), (1, 1), (0, 1), (0, 0)) if forward else ((0, 1), (1, 1), (1, 0), (0, 0))
    for _ in range(cycles):
        for va, vb in seq:
            (a.drive_high if va else a.drive_low)()
            (b.drive_high if vb else b.drive_low)()


def test_encoder_ticks_count_the_quadrature_cycles_both_ways():
    factory = MockFactory()
    encoders = GpioEncoders((17, 27), (22, 16), pin_factory=factory)
    la, lb, ra, rb = (factory.pin(p) for p in (17, 27, 22, 16))
    try:
        _turn(la, lb, 1)
        _turn(ra, rb, 1, forward=False)
        left0, right0 = encoders.ticks()
        _turn(la, lb, 12)
        _turn(ra, rb, 7, forward=False)
        left, right = encoders.ticks()
        assert (left - left0, right - right0) == (12, -7)
        _turn(la, lb, 1, forward=False)  # gpiozero counts a direction change from the first full cycle after it
        left1 = encoders.ticks()[0]
        _turn(la, lb, 5, forward=False)
        assert encoders.ticks()[0] - left1 == -5
    finally:
        encoders.close()


@pytest.mark.filterwarnings("ignore::gpiozero.PWMSoftwareFallback")
def test_a_hardware_body_answers_as_the_simulated_one():
    factory = MockFactory()
    pwm = MockFactory(pin_class=MockPWMPin)
    echoes = [factory.pin(e) for e in (24, 8, 9, 14, 18)]
    for trig, echo in zip((23, 25, 7, 11, 15), echoes, strict=True):
        factory.pin(trig, pin_class=MockTriggerPin, echo_pin=echo, echo_time=0.003)
    body = HardwareBody(
        sonars=GpioSonars([(s["trigger"], s["echo"]) for s in WIRING["sonars"]], pin_factory=factory),
        wheels=GpioWheels(WIRING["left_motor"], WIRING["right_motor"], max_wheel_speed=10.0, pin_factory=pwm),
        encoders=GpioEncoders((17, 27), (22, 16), pin_factory=factory),
    )
    try:
        assert body.sonars == 5
        due = np.array([True, False, True, False, False])
        got = _least_reading(lambda: body.sonar_readings(due))
        assert got.shape == (2,) and np.all((got > 0.4) & (got < 0.9))  # 3 ms echoes: 0.51 m
        body.drive(None, np.array([10.0, -10.0]))
        assert pwm.pin(5).state == 1 and pwm.pin(26).state == 1
        assert body.wheel_ticks() == (0, 0)
    finally:
        body.close()
    assert pwm.pin(5).state == 0  # closing stopped the motors


# ----------------------------------------------------------------------------- the fleet file
@pytest.mark.parametrize(("change", "message"), [
    ({"left_encoder": {"a": 5, "b": 27}}, "pins wired twice: GPIO [5]"),
    ({"sonars": WIRING["sonars"][:4]}, "sonars"),
    ({"right_motor": {"forward": 19}}, "give forward and backward"),
    ({"sonar_board": {"address": 8}}, "exactly one of sonars and sonar_board"),
    ({"left_encoder": {"a": 40, "b": 27}}, "left_encoder.a"),
])
def test_bad_wiring_is_one_line_naming_the_field(change, message):
    with pytest.raises(ScenarioError, match="hardware") as err:
        parse_fleet(_fleet({**WIRING, **change}))
    assert message in str(err.value)


def test_a_sonar_board_takes_the_i2c_pins():
    board = {k: v for k, v in WIRING.items() if k != "sonars"}
    fleet = parse_fleet(_fleet({**board, "sonar_board": {"bus": 1, "address": 0x08}}))
    assert fleet.robots[0].hardware.sonar_board.address == 8
    with pytest.raises(ScenarioError, match="I2C"):
        parse_fleet(_fleet({**board, "sonar_board": {}, "right_encoder": {"a": 2, "b": 16}}))


def test_hardware_off_a_raspberry_pi_fails_with_one_line(tmp_path, capsys):
    import yaml

    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(_fleet()))
    assert main(["robot", "--id", "1", "--fleet", str(path), "--hardware"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("--hardware:")
    path.write_text(yaml.safe_dump(_fleet(None)))
    assert main(["robot", "--id", "1", "--fleet", str(path), "--hardware"]) == 2
    assert "robots[id=1].hardware" in capsys.readouterr().err


def test_encoder_ticks_on_mock_pins_become_the_central_controllers_odometry():
    """Quadrature cycles on the pins → GpioEncoders' ticks → Sensing → the tracker's dead-reckoned pose."""
    import math

    from swarmshape.fleet import CameraPoses, Sensing
    from swarmshape.fleet.tracker import RobotTracker

    r, axle, per_rev = 0.0325, 0.12, 80
    factory = MockFactory()
    encoders = GpioEncoders((17, 27), (22, 16), pin_factory=factory)
    la, lb, ra, rb = (factory.pin(p) for p in (17, 27, 22, 16))
    tracker = RobotTracker([1], wheel_radius=r, axle=axle, ticks_per_rev=per_rev, gain=0.0)
    tracker.on_message(CameraPoses(sender=900, seq=0, t_sent=0.0, t_frame=0.0, poses=((1, 0.0, 0.0, 0.0),)), 0.0)

    def report(seq: int, t: float) -> None:
        tracker.on_message(Sensing(sender=1, seq=seq, t_sent=t, ranges=(1.0,) * 5, ticks=encoders.ticks(),
                                   t_measured=t), t)

    try:
        _turn(la, lb, 1)  # gpiozero counts from its first full cycle
        _turn(ra, rb, 1)
        report(1, 0.1)
        _turn(la, lb, per_rev)  # one revolution of each wheel, forward
        _turn(ra, rb, per_rev)
        report(2, 0.2)
        assert tracker.poses[0] == pytest.approx([2 * math.pi * r, 0.0, 0.0], abs=1e-9)
        _turn(la, lb, 1, forward=False)  # gpiozero counts a reversal from its first full cycle
        report(3, 0.3)
        x, y, h = tracker.poses[0]
        _turn(la, lb, 20, forward=False)  # a quarter revolution back on the left, forward on the right:
        _turn(ra, rb, 20)  # a turn in place to the left
        report(4, 0.4)
        assert tracker.poses[0, 2] - h == pytest.approx(2 * (20 / per_rev) * 2 * math.pi * r / axle, rel=1e-9)
        assert tracker.poses[0, :2] == pytest.approx([x, y], abs=1e-9)
    finally:
        encoders.close()
