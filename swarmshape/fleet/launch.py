"""Starting fleet processes: links for each role, a simulated fleet's file, and ``fleet up``'s launcher.

Roles and what each trusts (the keys it accepts messages from)::

    central   robots (sensing, heartbeat), camera (poses), world (truth)
    robot     central (commands to it), world (echoes to it)
    world     robots (wheels)

The central controller listens on the fleet file's ``network.listen``
endpoints; every other process connects to them (or, in ``client`` mode,
to ``network.connect``, a router). On localhost the others listen on a
free loopback port so that Zenoh's gossip can connect peers directly.

:class:`Launcher` is ``swarmshape fleet up``: it starts the world and one
process per robot (``swarmshape fleet world`` / ``swarmshape robot``, each
told the launcher's pid so it leaves when the launcher is gone), runs the
central controller in its own process, and stops every child — SIGTERM,
then SIGKILL after a grace period — however the mission ends, Ctrl-C
included.
"""

from __future__ import annotations

import math
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from .clock import FleetClock
from .config import FleetFile, parse_fleet
from .transport import FleetLink, LinkFaults, zenoh_config

__all__ = ["open_link", "simulated_fleet", "Launcher", "stop_launched", "CAMERA_ID", "WORLD_ID", "CENTRAL_ID"]

#: Sender ids of a generated simulated fleet (robots are numbered 1..N).
CENTRAL_ID, CAMERA_ID, WORLD_ID = 0, 60_000, 60_001
#: Seconds a child gets to leave after SIGTERM before SIGKILL.
STOP_GRACE = 3.0
#: Launchers with live children, so a signal handler can stop them.
_LIVE: set[Launcher] = set()


def _local(endpoint: str) -> bool:
    return "/127.0.0.1:" in endpoint or "/localhost:" in endpoint or "/[::1]:" in endpoint


def open_link(fleet: FleetFile, keys: dict[int, bytes], role: str, *, robot: int | None = None,
              clock: FleetClock, seed: int | None = None) -> FleetLink:
    """A :class:`FleetLink` for ``role`` (``central``, ``robot``, ``world``, ``camera``), subscribed to what it reads.

    The link's faults are the fleet file's: a robot's own on its sensing and
    heartbeats, each robot's on the central controller's commands to it.
    """
    net = fleet.network
    robots = {r.id: keys[r.id] for r in fleet.robots}
    rng = np.random.default_rng(seed)
    if role == "central":
        trusted = dict(robots)
        trusted.update({s.id: keys[s.id] for s in (fleet.camera, fleet.world) if s is not None})
        cfg = zenoh_config(mode=net.mode, listen=net.listen if net.mode == "peer" else None,
                           connect=net.connect or None, tls=net.tls)
        faults_to = {r.id: _faults(fleet.faults_for(r.id), rng, clock) for r in fleet.robots}
        link = FleetLink(fleet.fleet, fleet.central.id, keys[fleet.central.id], trusted, cfg,
                         faults_to=faults_to)
        for kind in ("sensing", "heartbeat", "camera", "truth"):
            link.subscribe(kind)
        return link
    connect = list(net.connect) if (net.mode == "client" or net.connect) else list(net.listen)
    listen = ["tcp/127.0.0.1:0"] if net.mode == "peer" and all(_local(e) for e in connect) else None
    cfg = zenoh_config(mode=net.mode, listen=listen, connect=connect, tls=net.tls)
    if role == "robot":
        if robot not in robots:
            raise ValueError(f"--id: robot {robot} is not in the fleet file")
        trusted = {fleet.central.id: keys[fleet.central.id]}
        if fleet.world is not None:
            trusted[fleet.world.id] = keys[fleet.world.id]
        link = FleetLink(fleet.fleet, robot, keys[robot], trusted, cfg,
                         faults=_faults(fleet.faults_for(robot), rng, clock))
        link.subscribe("command", robot)
        link.subscribe("echoes", robot)
        return link
    if role == "world":
        if fleet.world is None:
            raise ValueError("world: the fleet file has no world entry (id and key)")
        # the world plays the camera: its poses cross the fleet network and get the fleet's faults
        link = FleetLink(fleet.fleet, fleet.world.id, keys[fleet.world.id], robots, cfg,
                         faults=_faults(fleet.faults, rng, clock))
        link.subscribe("wheels")
        return link
    if role == "camera":
        if fleet.camera is None:
            raise ValueError("camera: the fleet file has no camera entry (id and key)")
        return FleetLink(fleet.fleet, fleet.camera.id, keys[fleet.camera.id], {}, cfg,
                         faults=_faults(fleet.faults, rng, clock))
    raise ValueError(f"unknown role {role!r}")


def _faults(f, rng: np.random.Generator, clock: FleetClock) -> LinkFaults | None:
    if not (f.loss or f.latency or f.jitter):
        return None
    return LinkFaults(loss=f.loss, latency=f.latency, jitter=f.jitter, rng=np.random.default_rng(rng.integers(2**63)),
                      time_scale=clock.time_scale)


def free_port() -> int:
    """A TCP port free on the loopback interface now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def simulated_fleet(robots: int, *, name: str = "sim", port: int | None = None, loss: float = 0.0,
                    latency: float = 0.0, jitter: float = 0.0, body: dict | None = None) -> dict:
    """A fleet file (a mapping) for ``robots`` simulated SonPIs on localhost, with fresh random keys.

    ``body`` (fleet-file ``body`` fields, e.g. :func:`scenario_body`) is every robot's; None: the defaults.
    """
    def keyed(i: int) -> dict:
        return {"id": i, "key": secrets.token_hex(32)}

    def robot(i: int) -> dict:
        return {**keyed(i), "body": dict(body)} if body else keyed(i)

    camera = keyed(CAMERA_ID)
    if body and "body_radius" in body:
        camera["marker_side"] = marker_side_for(float(body["body_radius"]))
    return {
        "fleet": name,
        "network": {"mode": "peer", "listen": [f"tcp/127.0.0.1:{port or free_port()}"]},
        "central": keyed(CENTRAL_ID),
        "camera": camera,
        "world": keyed(WORLD_ID),
        "robots": [robot(i) for i in range(1, robots + 1)],
        "faults": {"loss": loss, "latency": latency, "jitter": jitter},
    }


#: The camera entry's default marker side [m] (fleet file ``camera.marker_side``).
MARKER_SIDE = 0.10


def marker_side_for(body_radius: float) -> float:
    """The largest marker [m] (at most :data:`MARKER_SIDE`) that two touching robots' markers never overlap with.

    Two bodies touch at ``2 r`` between centres; a square of side ``s``
    turned any way reaches ``s / √2`` from its centre, so ``s ≤ √2 r``
    keeps touching robots' markers apart (overlapping markers hide each
    other from the detector). Rounded down to the millimetre.
    """
    return min(MARKER_SIDE, math.floor(1000.0 * math.sqrt(2.0) * body_radius) / 1000.0)


def scenario_body(scenario) -> dict:
    """The fleet-file ``body`` of the scenario's robots: its axle (``swarm.wheel_base``) and body radius, in metres."""
    u = scenario.units_per_metre
    return {"axle": float(scenario.swarm.wheel_base) / u, "body_radius": float(scenario.swarm.body_radius) / u}


def write_fleet_file(data: dict, path: Path) -> Path:
    """Write a fleet file readable by its owner only (it holds keys)."""
    parse_fleet(data)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as fh:
        yaml.safe_dump(data, fh, sort_keys=False)
    return path


class Launcher:
    """The child processes of ``fleet up``: the world and the robots, stopped together.

    Parameters
    ----------
    fleet_path
        The fleet file every child reads.
    scenario
        The scenario argument the world gets (a name or a file).
    overrides
        ``--set`` overrides the world applies too (the central's scenario must match).
    robots
        The fleet's robot ids.
    seed, time_scale
        Passed to every child.
    camera
        The world's camera mode (``noise`` or ``synthetic``).
    """

    def __init__(self, fleet_path: Path, scenario: str, *, overrides: list[str], robots: list[int], seed: int,
                 time_scale: float, camera: str = "noise"):
        self.fleet_path = fleet_path
        self.scenario = scenario
        self.overrides = overrides
        self.robots = robots
        self.seed = seed
        self.time_scale = time_scale
        self.camera = camera
        self.children_: dict[str, subprocess.Popen] = {}
        self.logs_: dict[str, Path] = {}

    def _spawn(self, name: str, args: list[str]) -> None:
        cmd = [sys.executable, "-m", "swarmshape", *args, "--parent", str(os.getpid()),
               "--time-scale", repr(self.time_scale)]
        log = self.fleet_path.parent / f"{name.replace(' ', '-')}.log"
        with open(log, "wb") as err:  # a file, not a pipe: a chatty child can never block on it
            self.children_[name] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                                    stderr=err)
        self.logs_[name] = log

    def start(self) -> None:
        """Start the world, then every robot."""
        _LIVE.add(self)
        sets = [a for o in self.overrides for a in ("--set", o)]
        self._spawn("world", ["fleet", "world", self.scenario, "--fleet", str(self.fleet_path),
                              "--seed", str(self.seed), "--camera", self.camera, *sets])
        for rid in self.robots:
            self._spawn(f"robot {rid}", ["robot", "--id", str(rid), "--fleet", str(self.fleet_path), "--simulated",
                                         "--seed", str(self.seed)])

    def kill(self, name: str) -> None:
        """SIGKILL one child (fault injection: a robot process dying mid-mission)."""
        proc = self.children_.get(name)
        if proc is not None and proc.poll() is None:
            proc.kill()

    def failed(self) -> list[str]:
        """One line per child that exited with an error before being stopped."""
        out = []
        for name, proc in self.children_.items():
            rc = proc.poll()
            if rc not in (None, 0, -signal.SIGKILL, -signal.SIGTERM):
                err = self.logs_[name].read_text(errors="replace").strip().splitlines()
                out.append(f"{name} exited with status {rc}: {err[-1] if err else 'no message'}")
        return out

    def stop(self) -> None:
        """SIGTERM every child, SIGKILL those still there after :data:`STOP_GRACE`, reap all."""
        for proc in self.children_.values():
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + STOP_GRACE
        for proc in self.children_.values():
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        _LIVE.discard(self)


def stop_launched() -> None:
    """Stop the children of every live :class:`Launcher` (for signal handlers)."""
    for launcher in list(_LIVE):
        launcher.stop()
