"""The robot fleet (Chapter 7): messages between the central controller, the robots and the camera.

So far: the authenticated wire format (:mod:`swarmshape.fleet.messages`),
the receiving end of a link, which counts what it drops and why
(:mod:`swarmshape.fleet.links`), the Zenoh transport
(:mod:`swarmshape.fleet.transport`) — these need the ``robots`` extra
(msgpack, eclipse-zenoh) — and SonPI's sensor models and pose estimation (:mod:`swarmshape.fleet.sonpi`:
HC-SR04 cones, encoders, odometry, the vision loop's complementary filter,
wheel limits and the watchdog) and the central controller's view of its
robots (:mod:`swarmshape.fleet.tracker`).
"""

from .links import LinkStats, Receiver
from .messages import (
    KINDS,
    MAX_MESSAGE_BYTES,
    VERSION,
    CameraPoses,
    Command,
    Heartbeat,
    MessageRefused,
    ReplayWindow,
    Sensing,
    decode,
    encode,
)

__all__ = ["KINDS", "MAX_MESSAGE_BYTES", "VERSION", "CameraPoses", "Command", "Heartbeat", "MessageRefused",
           "ReplayWindow", "Sensing", "decode", "encode", "LinkStats", "Receiver"]
