"""SonPI's hardware behind the robot node's body interface: sonars, wheel motors, encoders (gpiozero, smbus2).

Chapter 7's robots read five HC-SR04 sonars (through an Arduino over I²C on
the thesis's robots, or directly on GPIO), drive two wheel motors through an
H-bridge and count each wheel's quadrature encoder. :class:`HardwareBody`
wires them as the fleet file's ``hardware`` entry says and offers the same
methods as the simulated body (:class:`~swarmshape.fleet.robot.SimulatedBody`),
so :class:`~swarmshape.fleet.robot.RobotNode` drives either:

* :class:`GpioSonars` — one ``gpiozero.DistanceSensor`` per HC-SR04
  (trigger and echo pins); a reading at the sensor's ``max_distance`` is no
  echo (``inf``).
* :class:`I2cSonarBoard` — an Arduino at an I²C address answering a block
  read of its register with every sonar's distance as a little-endian
  16-bit word (:func:`decode_sonar_block`); read with ``smbus2``.
* :class:`GpioWheels` — two ``gpiozero.Motor`` (forward/backward pins and an
  optional PWM enable pin) or ``PhaseEnableMotor``; a wheel speed [rad/s]
  becomes a motor value ``clip(speed / max_wheel_speed · gain, -1, 1)``
  with a dead band below which the motor is off (:func:`motor_values`).
* :class:`GpioEncoders` — one ``gpiozero.RotaryEncoder`` per wheel; its
  steps are the wheel's ticks.

Every device takes a gpiozero pin factory (``pin_factory``; None: gpiozero's
default for the machine), so tests run them on gpiozero's ``MockFactory``.
Nothing is opened on import; on a machine without GPIO,
:func:`open_hardware` fails with one line naming the cause.
"""

from __future__ import annotations

import numpy as np

from ..errors import ScenarioError

__all__ = ["decode_sonar_block", "motor_values", "GpioSonars", "I2cSonarBoard", "GpioWheels", "GpioEncoders",
           "HardwareBody", "open_hardware", "NO_ECHO_WORDS"]

#: Words of an I²C sonar block that mean "no echo": 0 (no pulse measured) and 0xFFFF (timed out).
NO_ECHO_WORDS = (0, 0xFFFF)
#: gpiozero reports a missing echo as ``max_distance``: a reading within float rounding of it is no echo.
AT_MAX_DISTANCE = 1.0 - 1e-6
#: Metres per unit of the I²C board's words.
BOARD_UNITS = {"mm": 1e-3, "cm": 1e-2}


def decode_sonar_block(block, count: int, unit: str = "mm") -> np.ndarray:
    """Distances ``(count,)`` [m] from an I²C sonar board's block: little-endian 16-bit words, ``inf`` for no echo.

    Parameters
    ----------
    block
        The bytes read (at least ``2 * count``).
    count
        Sonars on the board.
    unit
        What one unit of a word is: ``mm`` or ``cm``.
    """
    data = bytes(block)
    if len(data) < 2 * count:
        raise ValueError(f"sonar block: {len(data)} bytes, need {2 * count} for {count} sonars")
    words = np.frombuffer(data[: 2 * count], dtype="<u2").astype(np.float64)
    out = words * BOARD_UNITS[unit]
    out[np.isin(words, NO_ECHO_WORDS)] = np.inf
    return out


def motor_values(wheels, max_wheel_speed: float, gain=1.0, dead_band: float = 0.0) -> np.ndarray:
    """Motor values in ``[-1, 1]`` for wheel speeds [rad/s]: ``clip(w / max · gain, -1, 1)``, 0 inside the dead band.

    ``gain`` (one per wheel, or one for both) calibrates a motor whose top
    speed differs from ``max_wheel_speed``; ``dead_band`` is the value under
    which the motor does not turn (it is then not driven at all).
    """
    v = np.clip(np.asarray(wheels, dtype=float) / max_wheel_speed * np.asarray(gain, dtype=float), -1.0, 1.0)
    return np.where(np.abs(v) < dead_band, 0.0, v)


class GpioSonars:
    """HC-SR04 sonars on GPIO pins, one ``gpiozero.DistanceSensor`` each.

    Parameters
    ----------
    pins
        ``[(trigger, echo), ...]`` GPIO pin names or numbers, in the mounts' order.
    max_distance
        The farthest echo read [m]; a reading there is no echo.
    offsets
        Calibration added to each reading [m].
    pin_factory
        gpiozero pin factory (None: the machine's default).
    """

    def __init__(self, pins, *, max_distance: float = 2.0, offsets=None, pin_factory=None):
        from gpiozero import DistanceSensor

        self.max_distance = float(max_distance)
        self.offsets = np.zeros(len(pins)) if offsets is None else np.asarray(offsets, dtype=float)
        self.sensors_ = [DistanceSensor(echo=echo, trigger=trig, max_distance=self.max_distance, queue_len=1,
                                        partial=True, pin_factory=pin_factory) for trig, echo in pins]

    @property
    def count(self) -> int:
        return len(self.sensors_)

    def readings(self) -> np.ndarray:
        """``(S,)`` each sonar's latest distance [m] (``inf``: no echo within ``max_distance``)."""
        d = np.array([s.distance for s in self.sensors_], dtype=float)
        far = d >= self.max_distance * AT_MAX_DISTANCE
        return np.where(far, np.inf, d + self.offsets)

    def close(self) -> None:
        for s in self.sensors_:
            s.close()


class I2cSonarBoard:
    """An I²C board (the thesis's Arduino) reporting every sonar's distance in one block read (smbus2).

    Parameters
    ----------
    bus
        I²C bus number (``/dev/i2c-<bus>``), or an open ``smbus2.SMBus``.
    address
        The board's 7-bit address.
    count
        Sonars on the board.
    register
        The register the block is read from.
    unit
        Unit of the board's words (``mm`` or ``cm``).
    offsets
        Calibration added to each reading [m].
    """

    def __init__(self, bus=1, *, address: int = 0x08, count: int = 5, register: int = 0, unit: str = "mm",
                 offsets=None):
        if isinstance(bus, int):
            from smbus2 import SMBus

            bus = SMBus(bus)
        self.bus_ = bus
        self.address = address
        self.count = count
        self.register = register
        self.unit = unit
        self.offsets = np.zeros(count) if offsets is None else np.asarray(offsets, dtype=float)

    def readings(self) -> np.ndarray:
        """``(S,)`` distances [m] from one block read (``inf``: no echo)."""
        block = self.bus_.read_i2c_block_data(self.address, self.register, 2 * self.count)
        return decode_sonar_block(block, self.count, self.unit) + self.offsets

    def close(self) -> None:
        self.bus_.close()


class GpioWheels:
    """Two wheel motors on an H-bridge: ``gpiozero.Motor`` (forward, backward[, enable]) or ``PhaseEnableMotor``.

    Parameters
    ----------
    left, right
        Each motor's pins: ``{"forward": F, "backward": B, "enable": E or None}`` or
        ``{"phase": P, "enable": E}``.
    max_wheel_speed
        The wheel speed [rad/s] a motor value of 1 gives (before ``gain``).
    gain
        Per-wheel calibration ``(left, right)`` of the motor value.
    dead_band
        Motor values under which the motor is not driven.
    pin_factory
        gpiozero pin factory (None: the machine's default).
    """

    def __init__(self, left: dict, right: dict, *, max_wheel_speed: float, gain=(1.0, 1.0), dead_band: float = 0.0,
                 pin_factory=None):
        self.max_wheel_speed = float(max_wheel_speed)
        self.gain = np.asarray(gain, dtype=float)
        self.dead_band = float(dead_band)
        self.motors_ = [_motor(spec, pin_factory) for spec in (left, right)]

    def drive(self, wheels) -> np.ndarray:
        """Set the motors for wheel speeds ``(left, right)`` [rad/s]; the motor values set."""
        values = motor_values(wheels, self.max_wheel_speed, self.gain, self.dead_band)
        for motor, v in zip(self.motors_, values, strict=True):
            motor.value = float(v)
        return values

    def stop(self) -> None:
        for motor in self.motors_:
            motor.stop()

    def close(self) -> None:
        for motor in self.motors_:
            motor.close()


def _motor(spec: dict, pin_factory):
    from gpiozero import Motor, PhaseEnableMotor

    if "phase" in spec:
        return PhaseEnableMotor(spec["phase"], spec["enable"], pwm=True, pin_factory=pin_factory)
    return Motor(spec["forward"], spec["backward"], enable=spec.get("enable"), pwm=True, pin_factory=pin_factory)


class GpioEncoders:
    """The wheels' quadrature encoders, one ``gpiozero.RotaryEncoder`` each; its steps are the wheel's ticks.

    Parameters
    ----------
    left, right
        Each encoder's ``(a, b)`` pins.
    pin_factory
        gpiozero pin factory (None: the machine's default).
    """

    def __init__(self, left, right, *, pin_factory=None):
        from gpiozero import RotaryEncoder

        self.encoders_ = [RotaryEncoder(a, b, max_steps=0, pin_factory=pin_factory) for a, b in (left, right)]

    def ticks(self) -> tuple[int, int]:
        """Ticks counted so far ``(left, right)`` (forward positive)."""
        return int(self.encoders_[0].steps), int(self.encoders_[1].steps)

    def close(self) -> None:
        for e in self.encoders_:
            e.close()


class HardwareBody:
    """A SonPI's sonars, motors and encoders, with the simulated body's methods.

    Parameters
    ----------
    sonars
        :class:`GpioSonars` or :class:`I2cSonarBoard`.
    wheels
        :class:`GpioWheels`.
    encoders
        :class:`GpioEncoders`.
    """

    def __init__(self, *, sonars, wheels: GpioWheels, encoders: GpioEncoders):
        self.sonar_source = sonars
        self.wheels = wheels
        self.encoders = encoders

    @property
    def sonars(self) -> int:
        """Sonars on the body."""
        return self.sonar_source.count

    def hear(self, message) -> None:
        """Physics messages are for simulated bodies; real sonars hear the world."""

    def sonar_readings(self, due: np.ndarray, sonar=None, rng=None) -> np.ndarray:
        """The ``due`` sonars' latest readings [m] (``inf``: no echo); real readings need no sensor model."""
        return self.sonar_source.readings()[due]

    def drive(self, link, wheels: np.ndarray) -> None:
        """Turn the wheels at ``wheels`` (left, right) [rad/s] (``link`` unused: the motors are here)."""
        self.wheels.drive(wheels)

    def wheel_ticks(self, travel=None, wheel_radius=None, encoder=None) -> tuple[int, int]:
        """The encoders' counts ``(left, right)`` (the commanded travel is not what the wheels rolled)."""
        return self.encoders.ticks()

    def close(self) -> None:
        """Stop the motors and release every pin."""
        self.wheels.stop()
        for part in (self.wheels, self.encoders, self.sonar_source):
            part.close()


def open_hardware(spec, body, *, pin_factory=None) -> HardwareBody:
    """The :class:`HardwareBody` a robot's fleet-file ``hardware`` entry describes.

    Raises :class:`~swarmshape.errors.ScenarioError` with one line when the
    drivers are not installed or the machine has no GPIO (or I²C) to drive.
    """
    try:
        import gpiozero  # noqa: F401
    except ImportError:
        raise ScenarioError('--hardware: gpiozero is not installed (pip install "swarmshape[robots]")') from None
    from gpiozero.exc import BadPinFactory, GPIOZeroError

    try:
        if spec.sonar_board is not None:
            b = spec.sonar_board
            sonars = I2cSonarBoard(b.bus, address=b.address, count=spec.sonar_count, register=b.block_register,
                                   unit=b.unit, offsets=spec.sonar_offsets)
        else:
            sonars = GpioSonars([(s.trigger, s.echo) for s in spec.sonars], max_distance=spec.sonar_max_distance,
                                offsets=spec.sonar_offsets, pin_factory=pin_factory)
        wheels = GpioWheels(spec.left_motor.pins(), spec.right_motor.pins(), max_wheel_speed=body.max_wheel_speed,
                            gain=(spec.left_motor.gain, spec.right_motor.gain), dead_band=spec.dead_band,
                            pin_factory=pin_factory)
        encoders = GpioEncoders((spec.left_encoder.a, spec.left_encoder.b),
                                (spec.right_encoder.a, spec.right_encoder.b), pin_factory=pin_factory)
    except BadPinFactory:
        raise ScenarioError("--hardware: this machine has no GPIO that gpiozero can drive "
                            "(run it on the robot's Raspberry Pi)") from None
    except FileNotFoundError as err:
        raise ScenarioError(f"--hardware: no I2C bus {err.filename} on this machine "
                            "(enable I2C on the robot's Raspberry Pi)") from None
    except (GPIOZeroError, OSError) as err:
        raise ScenarioError(f"--hardware: {type(err).__name__}: {err}") from None
    return HardwareBody(sonars=sonars, wheels=wheels, encoders=encoders)


