"""``swarmshape export``: MP4 and MCAP (Foxglove schemas) written into the run directory and read back."""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarmshape.cli import main
from swarmshape.record import load_run

mcap = pytest.importorskip("mcap")
pytest.importorskip("mcap_protobuf")
pytest.importorskip("foxglove_schemas_protobuf")
imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A short ellipse mission among moving obstacles (regions, movers, sensor ranges recorded)."""
    out = tmp_path_factory.mktemp("export") / "run"
    assert main(["run", "ch7-case3-dynamic", "--strategy", "ellipse", "--max-time", "6", "--out", str(out),
                 "--no-plot", "--quiet"]) == 0
    return out


def _messages(path, topics=None):
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        return [(ch.topic, m.log_time, dec) for _, ch, m, dec in reader.iter_decoded_messages(topics=topics)]


def test_the_mcap_holds_the_scene_poses_scans_and_events_of_the_run(run_dir, capsys):
    assert main(["export", str(run_dir), "--mcap"]) == 0
    assert "replay.mcap" in capsys.readouterr().out
    r = load_run(run_dir)
    fr = r.frames
    msgs = _messages(run_dir / "replay.mcap")
    topics = {t for t, _, _ in msgs}
    assert {"/world", "/agents", "/regions", "/moving_obstacles", "/agent_0/scan"} <= topics
    agents = [(t, m) for topic, t, m in msgs if topic == "/agents"]
    assert len(agents) == len(fr["t"])
    t0, first = agents[0]
    assert t0 == round(fr["t"][0] * 1e9)
    xy = np.array([[p.position.x, p.position.y] for p in first.poses])
    assert np.allclose(xy, fr["positions"][0][fr["alive"][0]], atol=1e-5)
    q = first.poses[0].orientation  # heading about z
    assert 2 * np.arctan2(q.z, q.w) == pytest.approx(float(fr["headings"][0][0]), abs=1e-5)
    world = next(m for topic, _, m in msgs if topic == "/world")
    assert len(world.entities) == 1 + len(r.world_polygons)  # the arena and every static obstacle
    scan = next(m for topic, _, m in msgs if topic == "/agent_0/scan")
    rec = fr["ranges"][0][0].astype(float)
    got = np.array(scan.ranges)
    assert np.array_equal(np.isfinite(got), np.isfinite(rec)) and np.allclose(got[np.isfinite(got)],
                                                                              rec[np.isfinite(rec)])
    movers = next(m for topic, _, m in msgs if topic == "/moving_obstacles")
    assert len(movers.entities) == len(r.moving_shapes)
    regions = [m for topic, _, m in msgs if topic == "/regions"]
    assert regions and all(len(m.entities) >= 1 for m in regions)


def test_events_become_foxglove_log_messages(tmp_path, run_dir):
    from swarmshape.viz.mcap import write_mcap

    r = load_run(run_dir)
    r.events.append({"kind": "failure_detected", "agents": [2], "t": 1.5})
    write_mcap(r, tmp_path / "x.mcap")
    logs = [(t, m) for _, t, m in _messages(tmp_path / "x.mcap", topics=["/events"])]
    assert len(logs) == len(r.events)
    t, last = logs[-1]
    assert t == 1_500_000_000 and last.message.startswith("failure_detected:") and last.level == 3  # WARNING


def test_the_mp4_has_every_recorded_frame_at_its_rate(run_dir, capsys):
    assert main(["export", str(run_dir), "--mp4", "--fps", "10"]) == 0
    frames = imageio_ffmpeg.read_frames(str(run_dir / "replay.mp4"))
    meta = next(frames)
    images = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in frames]
    assert meta["fps"] == 10 and meta["size"] == (640, 640)
    assert len(images) == len(load_run(run_dir).frames["t"])
    assert np.abs(images[0].astype(int) - images[-1].astype(int)).sum() > 0  # the swarm moved


def test_exports_are_the_runs_own_files_and_never_replace_a_users(tmp_path, run_dir, capsys):
    manifest = json.loads((run_dir / ".swarmshape-run.json").read_text())
    assert {"replay.mcap", "replay.mp4"} <= set(manifest["files"])
    # a later run into the same directory replaces them, as the run's own files
    assert main(["run", "ch7-case1-open", "--max-time", "1", "--out", str(run_dir), "--no-plot", "--quiet"]) == 0
    assert not (run_dir / "replay.mp4").exists()
    # a user's file of that name is never overwritten
    (run_dir / "replay.mcap").write_text("mine")
    assert main(["export", str(run_dir), "--mcap"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not this run's" in err[0]
    assert (run_dir / "replay.mcap").read_text() == "mine"
    assert not [p for p in run_dir.iterdir() if p.name.endswith(".tmp.mcap")]
    # not a run directory; nothing asked for
    assert main(["export", str(tmp_path), "--mp4"]) == 2
    assert "not a swarmshape run directory" in capsys.readouterr().err
    assert main(["export", str(run_dir)]) == 2
    assert "give --mp4, --mcap" in capsys.readouterr().err


def test_the_shipped_foxglove_layout_names_only_topics_the_export_writes():
    from pathlib import Path

    from swarmshape.viz.mcap import TOPICS

    layout = json.loads((Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "swarmshape-layout.json")
                        .read_text())
    shown = set(layout["configById"]["3D!swarmshape"]["topics"])
    assert shown - {"/agent_0/scan"} <= set(TOPICS)
    assert layout["configById"]["RosOut!swarmshape"]["topicToRender"] == "/events"


def test_a_damaged_run_directory_is_one_line_and_gains_no_file(tmp_path, run_dir, capsys):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(run_dir, bad)
    (bad / "trajectory.npz").write_bytes((bad / "trajectory.npz").read_bytes()[:300])
    before = sorted(p.name for p in bad.iterdir())
    for cmd in (["export", str(bad), "--mcap"], ["view", str(bad), "--no-open"]):
        assert main(cmd) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("RUN_DIR:") and "cannot be read" in err[0]
    assert sorted(p.name for p in bad.iterdir()) == before
