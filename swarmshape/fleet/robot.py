"""A robot node: what runs on each SonPI (or stands in for one) — commands in, sensing out.

:class:`RobotNode` is the robot's side of Chapter 7's exchange, the same
whatever body it drives:

* every valid command from the central controller (authenticated, in
  sequence) sets the wheels' target; :class:`~swarmshape.fleet.sonpi.WheelGuard`
  keeps the wheels within their speed and acceleration limits whatever
  arrives and stops them when no valid command came for the watchdog's
  timeout;
* the encoders count the wheels' rotation (:func:`~swarmshape.fleet.sonpi.encoder_ticks`,
  with their drift);
* each sonar pings when its last ping is at least 60 ms old
  (:func:`~swarmshape.fleet.sonpi.ping_due`) and reads the echo through the
  HC-SR04 model (:func:`~swarmshape.fleet.sonpi.hcsr04_readings`);
* every fleet cycle (250 ms) it sends its latest readings and tick counts
  (:class:`~swarmshape.fleet.messages.Sensing`); before its first full set
  of readings it sends heartbeats.

The body is passed in. :class:`SimulatedBody` is a SonPI simulated by the
world process: its motors are :class:`~swarmshape.fleet.messages.Wheels`
messages to the world, its sonars hear the world's
:class:`~swarmshape.fleet.messages.Echoes` through the HC-SR04 model and its
encoders count the guarded wheels' travel.
:class:`~swarmshape.fleet.hardware.HardwareBody` drives real motors and
reads real sonars and encoders with the same methods (``sonars``, ``hear``,
``drive``, ``sonar_readings``, ``wheel_ticks``). A robot process knows only
what its own sensors report.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from .clock import FleetClock, Pacer
from .messages import Command, Echoes, Heartbeat, Sensing, Wheels
from .sonpi import HCSR04, Encoder, WheelGuard, encoder_ticks, hcsr04_readings, ping_due

__all__ = ["SimulatedBody", "RobotNode", "BODY_STEP"]

#: The robot's control loop period [s of fleet time]: wheels, encoders and pings are updated this often.
BODY_STEP = 0.05


class SimulatedBody:
    """A SonPI body simulated by the world process (motors and sonars over the fleet's physics topics).

    Parameters
    ----------
    robot
        This robot's id.
    sonars
        Sonars on the body.
    world
        The world process's sender id (echoes from anyone else are ignored).
    """

    def __init__(self, robot: int, *, sonars: int = 5, world: int):
        self.robot = robot
        self.sonars = sonars
        self.world = world
        self.echoes_ = np.full(sonars, np.inf)
        self.seq_ = 0

    def hear(self, message) -> None:
        """Take an :class:`Echoes` message of the world meant for this robot."""
        if isinstance(message, Echoes) and message.sender == self.world and message.robot == self.robot:
            d = np.full(self.sonars, np.inf)
            d[: min(self.sonars, len(message.distances))] = message.distances[: self.sonars]
            self.echoes_ = d

    def sonar_readings(self, due: np.ndarray, sonar: HCSR04, rng: np.random.Generator) -> np.ndarray:
        """What the ``due`` sonars read of their echoes: the HC-SR04 model (quantised, noisy, limited)."""
        return hcsr04_readings(self.echoes_[due], sonar, rng)

    def wheel_ticks(self, travel: np.ndarray, wheel_radius: float, encoder: Encoder) -> tuple[int, int]:
        """What the encoders count for the wheels' ``travel`` [m] (with their drift)."""
        ticks = encoder_ticks(np.asarray(travel, dtype=float)[None], wheel_radius, encoder)[0]
        return int(ticks[0]), int(ticks[1])

    def drive(self, link, wheels: np.ndarray) -> None:
        """Turn the wheels at ``wheels`` (left, right) [rad/s]: tell the world."""
        self.seq_ += 1
        link.send(Wheels(sender=self.robot, seq=self.seq_, t_sent=time.time(),
                         wheels=(float(wheels[0]), float(wheels[1]))))


class RobotNode:
    """One robot's loop: commands → guarded wheels → body; sonars and encoders → sensing every cycle.

    Parameters
    ----------
    entry
        This robot's fleet-file entry (id, body).
    fleet
        The validated fleet file (central id, cycle, watchdog).
    body
        The motors and sonars (:class:`SimulatedBody`, or hardware drivers).
    link
        This robot's :class:`~swarmshape.fleet.transport.FleetLink`.
    clock
        The fleet clock.
    sonar, encoder
        The sensors' models; default an HC-SR04 and the body's encoder.
    rng
        Random generator of the sonars' noise.
    """

    def __init__(self, entry, fleet, *, body, link, clock: FleetClock, sonar: HCSR04 | None = None,
                 encoder: Encoder | None = None, rng: np.random.Generator | None = None):
        self.entry = entry
        self.fleet = fleet
        self.body = body
        self.link = link
        self.clock = clock
        self.sonar = sonar if sonar is not None else HCSR04()
        b = entry.body
        self.encoder = encoder if encoder is not None else Encoder(ticks_per_rev=b.ticks_per_rev,
                                                                   drift_per_m=b.encoder_drift)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.guard_ = WheelGuard(max_speed=b.max_wheel_speed, max_accel=b.max_wheel_accel,
                                 watchdog=fleet.timeouts.watchdog)
        s = body.sonars
        self.travel_ = np.zeros(2)
        self.last_ping_ = np.full(s, -math.inf)
        self.readings_ = np.full(s, np.inf)
        self.pinged_ = np.zeros(s, dtype=bool)
        self.next_cycle_ = 0.0
        self.seq_ = 0
        self.commands_ = 0

    def take_messages(self, t: float) -> None:
        """Commands from the central controller to this robot set the wheels' target; echoes go to the body."""
        central = self.fleet.central.id
        for m in self.link.poll():
            if isinstance(m, Command):
                if m.sender == central and m.robot == self.entry.id:
                    self.guard_.command(m.wheels, t)
                    self.commands_ += 1
            else:
                self.body.hear(m)

    def drive(self, t: float, dt: float) -> None:
        """The guarded wheel speeds to the body; the wheels' travel for the encoders."""
        wheels = self.guard_.step(t, dt)
        self.body.drive(self.link, wheels)
        self.travel_ += wheels * self.entry.body.wheel_radius * dt

    def ping(self, t: float) -> None:
        """Each sonar whose last ping is old enough reads its echo."""
        due = ping_due(self.last_ping_, t, self.sonar)
        if np.any(due):
            self.readings_[due] = self.body.sonar_readings(due, self.sonar, self.rng)
            self.last_ping_[due] = t
            self.pinged_ |= due

    def report(self, t: float) -> None:
        """Every cycle: the readings and tick counts, or a heartbeat before the first full set of readings."""
        if t + 1e-9 < self.next_cycle_:
            return
        self.next_cycle_ = max(self.next_cycle_ + self.fleet.cycle, t)
        self.seq_ += 1
        now = time.time()
        if not self.pinged_.all():
            self.link.send(Heartbeat(sender=self.entry.id, seq=self.seq_, t_sent=now))
            return
        ticks = self.body.wheel_ticks(self.travel_, self.entry.body.wheel_radius, self.encoder)
        self.link.send(Sensing(sender=self.entry.id, seq=self.seq_, t_sent=now,
                               ranges=tuple(float(r) for r in self.readings_), ticks=ticks, t_measured=now))

    def step(self, dt: float = BODY_STEP) -> None:
        """One loop of the robot: messages, wheels, pings, report."""
        t = self.clock.now()
        self.take_messages(t)
        self.drive(t, dt)
        self.ping(t)
        self.report(t)

    @property
    def stopped(self) -> bool:
        """Whether the watchdog holds the wheels (no valid command within its timeout)."""
        return self.guard_.tripped

    def run(self, keep_going: Callable[[], bool], period: float = BODY_STEP) -> dict:
        """Loop until ``keep_going()`` is false; the loop's timing figures."""
        pacer = Pacer(self.clock, period)
        while keep_going():
            pacer.tick()
            self.step(period)
            pacer.wait()
        return pacer.summary("robot")
