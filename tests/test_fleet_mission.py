"""Missions over a simulated fleet: world, robot and central processes on localhost, real Zenoh sessions."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

pytest.importorskip("zenoh")
pytest.importorskip("msgpack")

from swarmshape.cli import main  # noqa: E402
from swarmshape.fleet.clock import FleetClock  # noqa: E402
from swarmshape.fleet.config import parse_fleet  # noqa: E402
from swarmshape.fleet.launch import Launcher, open_link, simulated_fleet, write_fleet_file  # noqa: E402
from swarmshape.fleet.messages import Command, Wheels  # noqa: E402
from swarmshape.fleet.transport import FleetLink, zenoh_config  # noqa: E402


def _events(run_dir):
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines() if line.strip()]


def test_fleet_up_runs_a_three_robot_mission_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["fleet", "up", "ch7-case1-open", "--simulated", "--time-scale", "2", "--out", str(out),
                   "--no-plot"])
    assert status == 0, capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    assert s["success"] and s["agents"] == 3 and s["fleet_robots"] == 3
    assert s["obstacle_collisions"] == 0
    assert s["link_accepted_sensing"] > 0 and s["link_accepted_cameraposes"] > 0
    assert s["link_dropped"] == 0 and s["link_lost"] == 0
    assert 0 < s["link_latency_sensing_p50_ms"] <= s["link_latency_sensing_p99_ms"]
    assert s["cycle_steps"] == s["steps"]
    assert (out / "trajectory.npz").exists() and (out / "timeseries.parquet").exists()
    printed = capsys.readouterr().out
    assert "link:" in printed and "3 simulated robots" in printed
    # the vision loop judged against the world's truth: every estimator logged, the fused one within a few cm
    for name in ("encoders", "camera", "fused"):
        assert s[f"estimate_error_{name}_p95_cm"] >= 0
    assert s["estimate_error_fused_p95_cm"] < 5.0
    with np.load(out / "estimates.npz") as z:
        assert z["truth"].shape == z["fused"].shape == z["encoders"].shape == (len(z["t"]), 3, 3)


def test_fleet_up_with_the_synthetic_camera_localises_from_rendered_frames(tmp_path, capsys):
    """The world renders frames of the true poses; the ArUco/LK localiser's poses steer the mission."""
    pytest.importorskip("cv2")
    out = tmp_path / "run"
    status = main(["fleet", "up", "ch7-case1-open", "--simulated", "--camera", "synthetic", "--out", str(out),
                   "--no-plot", "--quiet"])
    assert status == 0, capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    assert s["success"] and s["obstacle_collisions"] == 0
    assert s["camera_frames"] > 20
    assert s["camera_robot_frames_missing"] <= 0.1 * 3 * s["camera_frames"]
    assert s["estimate_error_camera_p95_cm"] < 2.0  # the localiser's own error, far under a body radius


def test_a_killed_robot_is_detected_and_the_rest_arrive(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["fleet", "up", "ch7-case1-open", "--simulated", "--time-scale", "2", "--out", str(out),
                   "--no-plot", "--kill", "2@2"])
    assert status == 0, capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    lost = [e for e in _events(out) if e["kind"] == "failure_detected"]
    assert len(lost) == 1 and lost[0]["agents"] == [1] and lost[0]["source"] == "link"
    assert 2.0 < lost[0]["t"] <= 2.0 + 2.0  # within 2 s of the kill
    assert s["success"] and s["failed_agents"] == 1 and s["links_lost"] == 1


@pytest.fixture
def world_and_robot(tmp_path):
    """The world and one robot as processes; the test plays the central controller."""
    data = simulated_fleet(1)
    path = write_fleet_file(data, tmp_path / "fleet.yaml")
    fleet = parse_fleet(data)
    launcher = Launcher(path, "ch7-case1-open", overrides=["swarm.count=1"], robots=[1], seed=0, time_scale=1.0)
    launcher.start()
    yield fleet, fleet.keys()
    launcher.stop()
    assert all(p.poll() is not None for p in launcher.children_.values())  # nothing left running


def test_a_robot_without_valid_commands_stops_within_the_watchdog(world_and_robot):
    fleet, keys = world_and_robot
    clock = FleetClock()
    central = open_link(fleet, keys, "central", clock=clock)
    # the test also listens to what the robot's motors do (the world's view)
    motors = FleetLink(fleet.fleet, 999, b"observer-key-0123456789", {1: keys[1]},
                       zenoh_config(connect=list(fleet.network.listen)))
    motors.subscribe("wheels", 1)
    try:
        seq, t_end = 0, time.monotonic() + 20.0
        driving = False
        while time.monotonic() < t_end and not driving:  # command until the wheels turn
            seq += 1
            central.send(Command(sender=0, seq=seq, t_sent=time.time(), robot=1, wheels=(3.0, 3.0)))
            driving = any(m.wheels[0] > 2.9 for m in motors.poll())
            time.sleep(0.05)
        assert driving, "the robot never drove its wheels"
        # a forged command (another key) must not keep it going
        forged = Command(sender=0, seq=seq + 1, t_sent=time.time(), robot=1, wheels=(3.0, 3.0))
        silent_at = time.monotonic()
        stopped_at = None
        while time.monotonic() - silent_at < 3.0 and stopped_at is None:
            from swarmshape.fleet.messages import encode
            from swarmshape.fleet.transport import key_expr

            central.put_raw(key_expr(fleet.fleet, "command", 1), encode(forged, b"not-the-central-key-000"))
            for m in motors.poll():
                if isinstance(m, Wheels) and m.wheels == (0.0, 0.0):
                    stopped_at = time.monotonic()
            time.sleep(0.02)
        assert stopped_at is not None
        assert stopped_at - silent_at <= fleet.timeouts.watchdog + 0.3  # watchdog, one robot step, delivery
    finally:
        motors.close()
        central.close()


def test_the_fleet_plant_drops_echoes_of_other_robots():
    from swarmshape.fleet.plant import robot_echo

    positions = np.array([[0.0, 0.0], [30.0, 0.0]])
    hits = np.array([[[22.0, 0.0], [0.0, 50.0]], [[8.0, 0.0], [30.0, -40.0]]])
    assert robot_echo(hits, positions, 16.0).tolist() == [[True, False], [True, False]]
    hits[0, 0] = np.nan
    assert not robot_echo(hits, positions, 16.0)[0, 0]


def _children_of(pid: int) -> list[int]:
    """Processes whose command line names ``--parent PID`` (the fleet's children), from /proc."""
    import os

    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                cmd = open(f"/proc/{entry}/cmdline", "rb").read().split(b"\0")
            except OSError:
                continue
            if b"--parent" in cmd and cmd[cmd.index(b"--parent") + 1: cmd.index(b"--parent") + 2] == [str(pid).encode()]:
                out.append(int(entry))
    return out


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_fleet_up_stopped_midway_leaves_no_process_and_no_output(tmp_path, sig):
    import signal
    import subprocess
    import sys

    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "swarmshape", "fleet", "up", "ch7-case1-open", "--simulated",
                             "--out", str(out), "--no-plot", "--quiet"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    t_end = time.monotonic() + 30.0
    while len(_children_of(proc.pid)) < 4 and time.monotonic() < t_end:  # world + 3 robots
        time.sleep(0.1)
    assert len(_children_of(proc.pid)) == 4
    time.sleep(1.0)
    proc.send_signal(getattr(signal, sig))
    proc.wait(timeout=15)
    assert proc.returncode != 0
    t_end = time.monotonic() + 5.0
    while _children_of(proc.pid) and time.monotonic() < t_end:
        time.sleep(0.1)
    assert _children_of(proc.pid) == []
    assert not out.exists()
