"""The fleet file: robots, keys, network, cycle, timeouts and link faults (validated like scenarios).

A fleet file is YAML; unknown keys are errors and every problem is one
``field.path: reason`` line (:class:`~swarmshape.errors.ScenarioError`)::

    fleet: lab                       # the key expressions' fleet name
    cycle: 0.25                      # sensing exchange period [s] (Chapter 7: 250 ms)
    timeouts: {failure: 1.0, watchdog: 0.5}
    network:
      mode: peer                     # peer (default) or client (toward a router)
      listen: [tcp/127.0.0.1:7447]   # the central controller listens here ...
      connect: []                    # ... and the others connect to it
      tls: {root_ca_certificate: ca.pem, listen_certificate: c.pem, listen_private_key: k.pem}
    central: {id: 0, key_file: keys/central.key}
    camera: {id: 900, key: 5f0c..., rate: 10, position_noise: 0.005, heading_noise: 0.02,
             arena: [3.9, 1.7], corner_inset: 0.08, marker_side: 0.1}   # arena...: a real camera's
    world: {id: 901, key: 77ab...}   # a simulated fleet's world process
    robots:
      - id: 1
        key: 1d9a...                 # at least 16 bytes as hex, or key_file
        body: {wheel_radius: 0.0325, axle: 0.12, max_wheel_speed: 10, max_wheel_accel: 40}
        faults: {loss: 0.2}          # this robot's links, over the fleet's
        hardware:                    # a real SonPI (swarmshape robot --hardware); BCM GPIO numbers
          sonar_board: {bus: 1, address: 0x08, unit: mm}   # or sonars: [{trigger: 23, echo: 24}, ...] (five)
          left_motor: {forward: 5, backward: 6, enable: 13, gain: 1.0}   # or {phase: P, enable: E}
          right_motor: {forward: 19, backward: 26, enable: 12}
          left_encoder: {a: 17, b: 27}
          right_encoder: {a: 22, b: 10}
          dead_band: 0.1             # motor values under this are not driven
          sonar_offsets: [0, 0, 0, 0, 0]   # calibration added to each reading [m]
    faults: {loss: 0.0, latency: 0.0, jitter: 0.0}

Lengths are metres and angles radians whatever the scenario's ``units``.

Keys are secrets: a ``key_file`` (relative to the fleet file) keeps them out
of the file; either way a key must be at least :data:`MIN_KEY_BYTES` long.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..config import Positive, format_validation_error
from ..errors import ScenarioError
from ..limits import read_yaml_file
from .transport import FLEET_NAME

__all__ = ["FleetFile", "RobotEntry", "Hardware", "load_fleet", "parse_fleet", "MIN_KEY_BYTES", "MAX_ROBOTS",
           "SONPI_SONARS"]

#: Shortest HMAC key accepted [bytes] (HMAC-SHA256's security needs at least 128 bits).
MIN_KEY_BYTES = 16
#: Longest key file read [bytes].
MAX_KEY_FILE_BYTES = 1024
#: Most robots one fleet file may hold.
MAX_ROBOTS = 1000
#: Largest sender id (the wire format's 16 bits).
MAX_ID = 65_535
#: Sonars on a SonPI (the central controller maps them to its five mounts).
SONPI_SONARS = 5
#: The I²C pins (BCM 2 and 3: SDA, SCL), taken when a sonar board is used.
I2C_PINS = (2, 3)


def _probability(v: float) -> float:
    if not math.isfinite(v) or not 0.0 <= v < 1.0:
        raise ValueError("must be in [0, 1)")
    return v


def _delay(v: float) -> float:
    if not math.isfinite(v) or not 0.0 <= v <= 10.0:
        raise ValueError("must be in [0, 10] seconds")
    return v


Probability = Annotated[float, AfterValidator(_probability)]
Delay = Annotated[float, AfterValidator(_delay)]
def _fleet_name(v: str) -> str:
    if not FLEET_NAME.match(v):
        raise ValueError("letters, digits, '_' and '-' only (1-64 characters)")
    return v


FleetName = Annotated[str, AfterValidator(_fleet_name)]
Endpoint = Annotated[str, Field(pattern=r"^(tcp|udp|tls|quic)/[A-Za-z0-9_.:\[\]-]{1,200}$")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Keyed(_Strict):
    """A sender: its id and its HMAC key (``key`` as hex, or ``key_file``)."""

    id: Annotated[int, Field(ge=0, le=MAX_ID)]
    key: str | None = None
    key_file: str | None = None

    @model_validator(mode="after")
    def _one_key(self):
        if (self.key is None) == (self.key_file is None):
            raise ValueError("give exactly one of key and key_file")
        if self.key is not None:
            try:
                raw = bytes.fromhex(self.key)
            except ValueError:
                raise ValueError("key must be hexadecimal") from None
            if len(raw) < MIN_KEY_BYTES:
                raise ValueError(f"key must be at least {MIN_KEY_BYTES} bytes ({2 * MIN_KEY_BYTES} hex digits)")
        return self


class Body(_Strict):
    """A SonPI's drive: wheel radius and axle [m], wheel limits [rad/s, rad/s²], encoder, body radius [m].

    ``slip`` is the simulated ground's wheel-slip noise (the standard
    deviation of each wheel's travel, as a fraction of it);
    ``encoder_drift`` the encoders' scale error per metre rolled.
    """

    wheel_radius: Positive = 0.0325
    axle: Positive = 0.12
    max_wheel_speed: Positive = 10.0
    max_wheel_accel: Positive = 40.0
    ticks_per_rev: Annotated[int, Field(ge=1, le=1_000_000)] = 80
    body_radius: Positive = 0.08
    slip: Annotated[float, Field(ge=0.0, le=0.5)] = 0.02
    encoder_drift: Annotated[float, Field(ge=0.0, le=0.1)] = 0.002


class Camera(Keyed):
    """The overhead camera: sender id and key, frame rate [Hz], pose noise (sd) [m, rad] of a simulated fleet's.

    A real camera (``swarmshape camera``) also needs the ``arena`` it sees
    ``[width, height]`` [m]; its corner markers' centres are
    ``corner_inset`` [m] inside each corner, the robots' markers have side
    ``marker_side`` [m], markers are detected every ``detect_every``
    frames (tracked between) and a robot unseen for ``lost_after`` frames
    is lost.
    """

    rate: Annotated[float, Field(gt=0.0, le=200.0)] = 10.0
    position_noise: Annotated[float, Field(ge=0.0, le=1.0)] = 0.005
    heading_noise: Annotated[float, Field(ge=0.0, le=1.0)] = 0.02
    arena: tuple[Annotated[float, Field(gt=0.0, le=1000.0)], Annotated[float, Field(gt=0.0, le=1000.0)]] | None = None
    corner_inset: Annotated[float, Field(ge=0.0, le=10.0)] = 0.08
    marker_side: Annotated[float, Field(gt=0.0, le=1.0)] = 0.10
    detect_every: Annotated[int, Field(ge=1, le=100)] = 3
    lost_after: Annotated[int, Field(ge=1, le=1000)] = 5


class Network(_Strict):
    """Zenoh: ``peer`` mode on explicit endpoints (default: the central controller listens on localhost)."""

    mode: Literal["peer", "client"] = "peer"
    listen: Annotated[list[Endpoint], Field(max_length=16)] = ["tcp/127.0.0.1:7447"]
    connect: Annotated[list[Endpoint], Field(max_length=16)] = []
    tls: dict[Literal["root_ca_certificate", "listen_certificate", "listen_private_key",
                      "connect_certificate", "connect_private_key"], str] = {}


class Timeouts(_Strict):
    """``failure``: a robot silent this long is declared failed [s]; ``watchdog``: a robot with no valid
    command this long stops [s]."""

    failure: Positive = 1.0
    watchdog: Positive = 0.5


class Faults(_Strict):
    """Link faults injected on every message: ``loss`` probability, ``latency`` and ``jitter`` [s]."""

    loss: Probability = 0.0
    latency: Delay = 0.0
    jitter: Delay = 0.0


#: A BCM GPIO number on the Raspberry Pi's header (0 and 1 are the HAT EEPROM's).
GpioPin = Annotated[int, Field(ge=2, le=27)]


class SonarPins(_Strict):
    """One HC-SR04 on GPIO: its trigger and echo pins."""

    trigger: GpioPin
    echo: GpioPin


class SonarBoard(_Strict):
    """An I²C board reporting every sonar (the thesis's Arduino): bus, 7-bit address, the register its block starts at, word unit."""

    bus: Annotated[int, Field(ge=0, le=255)] = 1
    address: Annotated[int, Field(ge=0x08, le=0x77)] = 0x08
    block_register: Annotated[int, Field(ge=0, le=255)] = 0
    unit: Literal["mm", "cm"] = "mm"


class MotorPins(_Strict):
    """One wheel's H-bridge: ``forward``/``backward`` (and an optional PWM ``enable``), or ``phase``/``enable``;
    ``gain`` calibrates its motor value."""

    forward: GpioPin | None = None
    backward: GpioPin | None = None
    phase: GpioPin | None = None
    enable: GpioPin | None = None
    gain: Annotated[float, Field(gt=0.0, le=10.0)] = 1.0

    @model_validator(mode="after")
    def _one_wiring(self):
        dual = self.forward is not None and self.backward is not None and self.phase is None
        phase = self.phase is not None and self.enable is not None and self.forward is None and self.backward is None
        if not (dual or phase):
            raise ValueError("give forward and backward (enable optional), or phase and enable")
        return self

    def pins(self) -> dict:
        """The wiring as the motor driver takes it."""
        if self.phase is not None:
            return {"phase": self.phase, "enable": self.enable}
        return {"forward": self.forward, "backward": self.backward, "enable": self.enable}

    def used(self) -> list[int]:
        return [p for p in (self.forward, self.backward, self.phase, self.enable) if p is not None]


class EncoderPins(_Strict):
    """One wheel's quadrature encoder: its A and B pins."""

    a: GpioPin
    b: GpioPin


class Hardware(_Strict):
    """A real SonPI's wiring and calibration (``swarmshape robot --hardware``).

    Exactly one of ``sonars`` (five HC-SR04 on GPIO, in the mounts' order:
    right, front-right, front, front-left, left) and ``sonar_board`` (an
    I²C board). Every GPIO pin is used once; a sonar board takes the I²C
    pins 2 and 3. ``sonar_max_distance`` [m] is the farthest echo a GPIO
    sonar reads; ``sonar_offsets`` [m] are added to the readings;
    ``dead_band`` is the motor value under which a motor is not driven.
    """

    sonars: Annotated[list[SonarPins], Field(min_length=SONPI_SONARS, max_length=SONPI_SONARS)] | None = None
    sonar_board: SonarBoard | None = None
    sonar_max_distance: Annotated[float, Field(gt=0.02, le=4.0)] = 2.0
    sonar_offsets: Annotated[list[Annotated[float, Field(ge=-0.5, le=0.5)]],
                             Field(min_length=SONPI_SONARS, max_length=SONPI_SONARS)] | None = None
    left_motor: MotorPins
    right_motor: MotorPins
    left_encoder: EncoderPins
    right_encoder: EncoderPins
    dead_band: Annotated[float, Field(ge=0.0, lt=0.5)] = 0.0

    @model_validator(mode="after")
    def _wiring(self):
        if (self.sonars is None) == (self.sonar_board is None):
            raise ValueError("give exactly one of sonars and sonar_board")
        pins = [p for s in (self.sonars or []) for p in (s.trigger, s.echo)]
        pins += self.left_motor.used() + self.right_motor.used()
        pins += [p for e in (self.left_encoder, self.right_encoder) for p in (e.a, e.b)]
        if self.sonar_board is not None:
            pins += list(I2C_PINS)
        dup = sorted({p for p in pins if pins.count(p) > 1})
        if dup:
            raise ValueError(f"pins wired twice: GPIO {dup}" + (" (2 and 3 are the sonar board's I2C)"
                                                               if set(dup) & set(I2C_PINS) else ""))
        return self

    @property
    def sonar_count(self) -> int:
        return SONPI_SONARS


class RobotEntry(Keyed):
    """One robot: id, key, body, faults of its own links (None: the fleet's), and its hardware (real robots)."""

    body: Body = Body()
    faults: Faults | None = None
    hardware: Hardware | None = None


class FleetFile(_Strict):
    """A validated fleet file (module docstring)."""

    fleet: FleetName
    cycle: Positive = 0.25
    timeouts: Timeouts = Timeouts()
    network: Network = Network()
    central: Keyed
    camera: Camera | None = None
    world: Keyed | None = None
    robots: Annotated[list[RobotEntry], Field(min_length=1, max_length=MAX_ROBOTS)]
    faults: Faults = Faults()

    @model_validator(mode="after")
    def _distinct_ids(self):
        ids = [s.id for s in self.senders()]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"ids must be distinct across central, camera, world and robots: {dup} repeated")
        return self

    def senders(self) -> list[Keyed]:
        """Central, camera, world and robots: everyone who signs messages."""
        return [self.central] + [s for s in (self.camera, self.world) if s is not None] + list(self.robots)

    def robot(self, rid: int) -> RobotEntry:
        """The robot with id ``rid`` (KeyError if the file has none)."""
        for r in self.robots:
            if r.id == rid:
                return r
        raise KeyError(rid)

    def faults_for(self, rid: int) -> Faults:
        """The faults on robot ``rid``'s links: its own, or the fleet's."""
        own = self.robot(rid).faults
        return own if own is not None else self.faults

    def keys(self, base: Path | None = None) -> dict[int, bytes]:
        """Every sender's key by id (key files read relative to ``base``)."""
        return {s.id: _key_bytes(s, base) for s in self.senders()}


def _key_bytes(sender: Keyed, base: Path | None) -> bytes:
    if sender.key is not None:
        return bytes.fromhex(sender.key)
    path = Path(sender.key_file)
    if not path.is_absolute() and base is not None:
        path = base / path
    try:
        raw = path.read_bytes()[: MAX_KEY_FILE_BYTES + 1]
    except OSError as err:
        raise ScenarioError(f"key_file: cannot read {path}: {err.strerror}") from None
    if len(raw) > MAX_KEY_FILE_BYTES:
        raise ScenarioError(f"key_file: {path} is longer than {MAX_KEY_FILE_BYTES} bytes")
    raw = raw.strip()
    if len(raw) < MIN_KEY_BYTES:
        raise ScenarioError(f"key_file: {path} holds fewer than {MIN_KEY_BYTES} bytes")
    return raw


def parse_fleet(data: Any, source: str = "fleet file") -> FleetFile:
    """Validate a mapping into a :class:`FleetFile`; :class:`ScenarioError` with one line per problem."""
    if not isinstance(data, dict):
        raise ScenarioError(f"(root): {source} must be a mapping of fields, got {type(data).__name__}")
    try:
        return FleetFile.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err)) from None


def load_fleet(path: str | Path) -> tuple[FleetFile, dict[int, bytes]]:
    """Read, validate and resolve a fleet file: the file and every sender's key."""
    fleet = parse_fleet(read_yaml_file(path), str(path))
    return fleet, fleet.keys(Path(path).resolve().parent)
