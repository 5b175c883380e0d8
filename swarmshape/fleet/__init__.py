"""The robot fleet (Chapter 7): a mission run over a network between separate processes.

* the authenticated wire format (:mod:`swarmshape.fleet.messages`) and the
  receiving end of a link, which counts what it drops and why
  (:mod:`swarmshape.fleet.links`);
* the Zenoh transport with injectable link faults (:mod:`swarmshape.fleet.transport`);
* the fleet file (:mod:`swarmshape.fleet.config`);
* SonPI's sensor models and pose estimation (:mod:`swarmshape.fleet.sonpi`:
  HC-SR04 cones, encoders, odometry, the vision loop's complementary
  filter, a differential drive, wheel limits and the watchdog);
* the central controller's view of its robots (:mod:`swarmshape.fleet.tracker`)
  and its plant (:mod:`swarmshape.fleet.plant`);
* a robot node and a simulated SonPI body (:mod:`swarmshape.fleet.robot`),
  the simulated fleet's world process (:mod:`swarmshape.fleet.world`);
* fleet time and pacing (:mod:`swarmshape.fleet.clock`), starting the
  processes (:mod:`swarmshape.fleet.launch`) and the commands
  (:mod:`swarmshape.fleet.commands`).

The network parts need the ``robots`` extra (msgpack, eclipse-zenoh).
"""

from .links import LinkStats, Receiver
from .messages import (
    KINDS,
    MAX_MESSAGE_BYTES,
    VERSION,
    CameraPoses,
    Command,
    Echoes,
    Heartbeat,
    MessageRefused,
    ReplayWindow,
    Sensing,
    Wheels,
    WorldTruth,
    decode,
    encode,
)

__all__ = ["KINDS", "MAX_MESSAGE_BYTES", "VERSION", "CameraPoses", "Command", "Echoes", "Heartbeat",
           "MessageRefused", "ReplayWindow", "Sensing", "Wheels", "WorldTruth", "decode", "encode", "LinkStats",
           "Receiver"]
