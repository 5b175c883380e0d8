"""Hostile messages during a simulated-fleet mission, a killed robot, a killed central controller.

    python experiments/fleet_security.py attack [--messages 1200] [--seed 0]
    python experiments/fleet_security.py kill-central [--robots 3]
    python experiments/fleet_security.py kill-robot [--at 5]

``attack``: ``fleet up ch7-case1-open`` with a fleet file this script
writes (so it knows the endpoint and the ids, not the keys) while a
separate Zenoh session publishes, on the robots' and the camera's key
expressions, forged messages (a wrong key), altered ones (a valid message
of a robot with bytes changed after signing), replays of messages the
central controller has already accepted, and messages from robot ids the
fleet does not have. Prints what was injected and what the central
controller's link statistics counted; every injected message must be
dropped.

``kill-central``: the world and the robots as processes, the central
controller as ``swarmshape fleet run``; the controller is SIGKILLed
mid-mission and the robots' wheel messages (their motors, as the world sees
them) show when each stopped.

``kill-robot``: ``fleet up --kill 2@T``; when the central controller
declared robot 2 failed and whether the rest arrived.
"""

from __future__ import annotations

import argparse
import json
import secrets
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from swarmshape.fleet.config import parse_fleet
from swarmshape.fleet.launch import Launcher, simulated_fleet, write_fleet_file
from swarmshape.fleet.messages import CameraPoses, Heartbeat, Sensing, encode
from swarmshape.fleet.transport import FleetLink, key_expr, zenoh_config

SCENARIO = "ch7-case1-open"


def _attacker(fleet, total: int, stop: threading.Event, counts: dict) -> None:
    """Publish ``total`` hostile messages early in the mission (about 250 per second)."""
    import zenoh

    session = zenoh.open(zenoh_config(listen=["tcp/127.0.0.1:0"], connect=list(fleet.network.listen)))
    captured: list[bytes] = []
    mine: set[bytes] = set()  # what this session published itself (it hears its own puts)

    def heard(sample) -> None:
        data = sample.payload.to_bytes()
        if data not in mine:
            captured.append(data)

    sub = session.declare_subscriber(key_expr(fleet.fleet, "sensing", 1), heard)
    robots = [r.id for r in fleet.robots]
    wrong = secrets.token_bytes(32)
    rng = np.random.default_rng(0)
    kinds = ("forged", "altered", "replayed", "unknown_robot")
    sent = 0
    started = time.monotonic()
    time.sleep(2.0)  # the mission is under way and real sensing has been captured
    while sent < total and not stop.is_set():
        kind = kinds[sent % len(kinds)]
        rid = int(rng.choice(robots))
        now = time.time()
        if kind == "forged":
            msg = Sensing(sender=rid, seq=10**9 + sent, t_sent=now, ranges=(0.05,) * 5, ticks=(0, 0), t_measured=now)
            data, ke = encode(msg, wrong), key_expr(fleet.fleet, "sensing", rid)
        elif kind == "altered":
            if len(captured) < 2:
                time.sleep(0.01)
                continue
            raw = bytearray(captured[-2])
            raw[len(raw) // 2] ^= 0xFF
            data, ke = bytes(raw), key_expr(fleet.fleet, "sensing", 1)
        elif kind == "replayed":
            if len(captured) < 8:
                time.sleep(0.01)
                continue
            data, ke = captured[-8], key_expr(fleet.fleet, "sensing", 1)  # delivered a few cycles ago
        else:
            stranger = 40_000 + sent % 100
            msg = Heartbeat(sender=stranger, seq=sent, t_sent=now) if sent % 8 else CameraPoses(
                sender=stranger, seq=sent, t_sent=now, t_frame=now, poses=((1, 0.1, 0.1, 0.0),))
            data = encode(msg, wrong)
            ke = key_expr(fleet.fleet, "camera") if isinstance(msg, CameraPoses) else \
                key_expr(fleet.fleet, "heartbeat", stranger)
        mine.add(data)
        session.put(ke, data)
        counts[kind] = counts.get(kind, 0) + 1
        sent += 1
        time.sleep(0.002)
    counts["last_injected_s"] = round(time.monotonic() - started, 2)
    sub.undeclare()
    session.close()


def attack(args) -> int:
    with tempfile.TemporaryDirectory(prefix="swarmshape-attack-") as tmp:
        data = simulated_fleet(3)
        path = write_fleet_file(data, Path(tmp) / "fleet.yaml")
        fleet = parse_fleet(data)
        out = Path(tmp) / "run"
        stop, counts = threading.Event(), {}
        thread = threading.Thread(target=_attacker, args=(fleet, args.messages, stop, counts))
        thread.start()
        done = subprocess.run([sys.executable, "-m", "swarmshape", "fleet", "up", SCENARIO, "--simulated", "--fleet",
                               str(path), "--seed", str(args.seed), "--out", str(out), "--no-plot", "--quiet",
                               "--set", "run.max_time=60"], capture_output=True, text=True)
        stop.set()
        thread.join()
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        s = json.loads((out / "summary.json").read_text())
    last = counts.pop("last_injected_s", None)
    injected = sum(counts.values())
    dropped = {k: v for k, v in s.items() if k.startswith("link_dropped_")}
    print(json.dumps({"injected": counts, "injected_total": injected, "last_injected_s": last,
                      "success": s["success"],
                      "mission_time": s["mission_time"], "central_dropped": dropped,
                      "central_dropped_total": s["link_dropped"],
                      "accepted": {k: v for k, v in s.items() if k.startswith("link_accepted_")}}, indent=1))
    return 0 if s["link_dropped"] >= injected else 1


def kill_central(args) -> int:
    with tempfile.TemporaryDirectory(prefix="swarmshape-kill-") as tmp:
        data = simulated_fleet(args.robots)
        path = write_fleet_file(data, Path(tmp) / "fleet.yaml")
        fleet = parse_fleet(data)
        keys = fleet.keys()
        launcher = Launcher(path, SCENARIO, overrides=[], robots=[r.id for r in fleet.robots], seed=0,
                            time_scale=1.0)
        launcher.start()
        watch = FleetLink(fleet.fleet, 999, secrets.token_bytes(32), {r.id: keys[r.id] for r in fleet.robots},
                          zenoh_config(listen=["tcp/127.0.0.1:0"], connect=list(fleet.network.listen)))
        watch.subscribe("wheels")
        central = subprocess.Popen([sys.executable, "-m", "swarmshape", "fleet", "run", SCENARIO, "--fleet",
                                    str(path), "--out", str(Path(tmp) / "run"), "--no-plot", "--quiet"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            moving: set[int] = set()
            t_end = time.monotonic() + 30.0
            while len(moving) < args.robots and time.monotonic() < t_end:  # until every robot drives
                moving |= {m.sender for m in watch.poll() if max(abs(m.wheels[0]), abs(m.wheels[1])) > 0.5}
                time.sleep(0.01)
            time.sleep(args.after)
            central.kill()
            killed = time.monotonic()
            stopped: dict[int, float] = {}
            while len(stopped) < args.robots and time.monotonic() - killed < 5.0:
                for m in watch.poll():
                    if m.wheels == (0.0, 0.0) and m.sender not in stopped:
                        stopped[m.sender] = time.monotonic() - killed
                time.sleep(0.005)
        finally:
            central.kill()
            central.wait()
            watch.close()
            launcher.stop()
    print(json.dumps({"robots": args.robots, "driving_before_kill": sorted(moving),
                      "stop_after_kill_s": {str(k): round(v, 3) for k, v in sorted(stopped.items())},
                      "watchdog_s": fleet.timeouts.watchdog}, indent=1))
    return 0 if len(stopped) == args.robots and max(stopped.values()) <= fleet.timeouts.watchdog + 0.1 else 1


def kill_robot(args) -> int:
    with tempfile.TemporaryDirectory(prefix="swarmshape-killr-") as tmp:
        out = Path(tmp) / "run"
        done = subprocess.run([sys.executable, "-m", "swarmshape", "fleet", "up", SCENARIO, "--simulated", "--out",
                               str(out), "--no-plot", "--quiet", "--kill", f"2@{args.at}", "--seed",
                               str(args.seed)], capture_output=True, text=True)
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        s = json.loads((out / "summary.json").read_text())
        events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines() if x.strip()]
    lost = [e for e in events if e["kind"] == "failure_detected"]
    print(json.dumps({"killed_at": args.at, "detected": [(e["agents"], e["t"]) for e in lost],
                      "detection_delay_s": [round(e["t"] - args.at, 3) for e in lost], "success": s["success"],
                      "mission_time": s["mission_time"], "failed_agents": s["failed_agents"]}, indent=1))
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    a = sub.add_parser("attack")
    a.add_argument("--messages", type=int, default=1200)
    a.add_argument("--seed", type=int, default=0)
    a.set_defaults(func=attack)
    c = sub.add_parser("kill-central")
    c.add_argument("--robots", type=int, default=3)
    c.add_argument("--after", type=float, default=2.0, help="seconds of driving before the kill")
    c.set_defaults(func=kill_central)
    r = sub.add_parser("kill-robot")
    r.add_argument("--at", type=float, default=4.0)
    r.add_argument("--seed", type=int, default=0)
    r.set_defaults(func=kill_robot)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
