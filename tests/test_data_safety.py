"""Nothing of the user's is lost: run directories, names, stale staging, signals, permissions."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from swarmshape.cli import main
from swarmshape.errors import ScenarioError
from swarmshape.rundir import MANIFEST, STAGING_MARKER, RunDirWriter, clean_stale_staging, safe_name

RUN = ["--quiet", "--no-plot", "--max-time", "0.2"]


@pytest.fixture
def scenario_file(tmp_path, tiny_scenario_dict):
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(tiny_scenario_dict))
    return p


def test_a_directory_with_a_summary_json_is_not_taken_for_a_run(tmp_path, scenario_file, capsys):
    r = tmp_path / "r"
    r.mkdir()
    (r / "summary.json").write_text("{}")
    (r / "notes.md").write_text("notes")
    assert main(["run", str(scenario_file), "--out", str(r), *RUN]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a swarmshape run directory" in err[0]
    assert sorted(p.name for p in r.iterdir()) == ["notes.md", "summary.json"]
    assert (r / "notes.md").read_text() == "notes"


def test_rerun_replaces_only_its_own_files_and_refuses_added_ones(tmp_path, scenario_file, capsys):
    r = tmp_path / "r"
    assert main(["run", str(scenario_file), "--out", str(r), *RUN]) == 0
    manifest = json.loads((r / MANIFEST).read_text())
    assert "summary.json" in manifest["files"] and set(manifest["files"]) <= {p.name for p in r.iterdir()}
    assert main(["run", str(scenario_file), "--out", str(r), *RUN, "--seed", "5"]) == 0  # a clean rerun replaces
    assert json.loads((r / "summary.json").read_text())["seed"] == 5
    (r / "analysis.ipynb").write_text("mine")
    capsys.readouterr()
    assert main(["run", str(scenario_file), "--out", str(r), *RUN]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "analysis.ipynb" in err[0]
    assert (r / "analysis.ipynb").read_text() == "mine"
    assert json.loads((r / "summary.json").read_text())["seed"] == 5


def test_a_forged_manifest_cannot_claim_a_users_file(tmp_path, scenario_file):
    r = tmp_path / "r"
    r.mkdir()
    (r / "thesis.tex").write_text("years of work")
    (r / MANIFEST).write_text(json.dumps({"files": ["thesis.tex", "../s.yaml"]}))
    assert main(["run", str(scenario_file), "--out", str(r), *RUN]) == 2
    assert (r / "thesis.tex").read_text() == "years of work"
    assert scenario_file.exists()


@pytest.mark.parametrize("name", ["../../../escape", "/tmp/abs-escape", "a/b\\c", "..", "x" * 500, "\x00\n"])
def test_the_default_run_directory_stays_under_runs(tmp_path, tiny_scenario_dict, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(dict(tiny_scenario_dict, name=name[:200])))
    assert main(["run", str(p), *RUN]) == 0
    made = list((tmp_path / "runs").iterdir())
    assert len(made) == 1 and made[0].is_dir() and (made[0] / MANIFEST).is_file()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["runs", "s.yaml"]
    assert not os.path.exists("/tmp/abs-escape-apf-3")


def test_safe_name_rules():
    assert safe_name("../../etc/passwd") == "etc_passwd"
    assert safe_name("..") == "scenario"
    assert "/" not in safe_name("a/b") and len(safe_name("y" * 999)) <= 100
    assert safe_name("ch4-maze-80") == "ch4-maze-80"


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_staging_of_a_killed_run_is_cleaned(tmp_path):
    stale = tmp_path / f".r.tmp-{_dead_pid()}-abc123"
    stale.mkdir()
    (stale / STAGING_MARKER).write_text(json.dumps({"host": socket.gethostname(), "created": time.time()}))
    (stale / "summary.json").write_text("{}")
    live = tmp_path / f".r.tmp-{os.getpid()}-def456"  # this process is alive: left alone
    live.mkdir()
    (live / STAGING_MARKER).write_text(json.dumps({"host": socket.gethostname(), "created": time.time()}))
    users = tmp_path / ".r.tmp-1-zzz"  # no marker: not swarmshape's
    users.mkdir()
    assert clean_stale_staging(tmp_path) == 1
    assert not stale.exists() and live.exists() and users.exists()


@pytest.mark.parametrize("sig, status, line", [
    (signal.SIGTERM, 143, "terminated; no partial output left"),
    (signal.SIGINT, 2, "interrupted; no partial output left"),
], ids=["SIGTERM", "Ctrl-C"])
def test_a_stopped_run_leaves_no_staging_and_no_run(tmp_path, scenario_file, sig, status, line):
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmshape.cli", "run", str(scenario_file), "--out", str(out),
         "--quiet", "--no-plot", "--max-time", "40000"],
        stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )
    deadline = time.time() + 300  # a loaded machine may take long to import numpy and numba
    while time.time() < deadline and not any(p.name.startswith(".r.tmp-") for p in tmp_path.iterdir()):
        time.sleep(0.05)
    assert any(p.name.startswith(".r.tmp-") for p in tmp_path.iterdir()), "the run never started"
    time.sleep(0.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert err.strip().splitlines() == [line]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_permissions_follow_the_umask(tmp_path, scenario_file):
    old = os.umask(0o027)
    try:
        assert main(["run", str(scenario_file), "--out", str(tmp_path / "r"), *RUN]) == 0
    finally:
        os.umask(old)
    r = tmp_path / "r"
    assert r.stat().st_mode & 0o777 == 0o750
    assert (r / "summary.json").stat().st_mode & 0o777 == 0o640


def test_bad_out_is_refused_before_the_run(tmp_path, scenario_file, capsys, monkeypatch):
    import swarmshape.sim

    def never(self):
        raise AssertionError("the simulation ran before --out was checked")

    monkeypatch.setattr(swarmshape.sim.Simulation, "run", never)
    (tmp_path / "afile").write_text("x")
    assert main(["run", str(scenario_file), "--out", "/proc/swarmshape-x/y", "--quiet"]) == 2
    assert main(["run", str(scenario_file), "--out", str(tmp_path / "afile"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("--out: ") for e in err)
    assert (tmp_path / "afile").read_text() == "x"


def test_writer_refuses_a_target_that_gained_files_during_the_run(tmp_path):
    out = tmp_path / "r"
    w = RunDirWriter(out)
    staging = w.open()
    (staging / "summary.json").write_text("{}")
    out.mkdir()
    (out / "late.txt").write_text("added meanwhile")
    with pytest.raises(ScenarioError, match="not empty"):
        w.commit()
    w.abort()
    assert (out / "late.txt").exists() and not staging.exists()


def _spawned_workers(pid: int) -> list[int]:
    """Pids of the multiprocessing workers whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and b"multiprocessing.spawn" in cmd:
            out.append(int(entry.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_terminated_sweep_leaves_no_worker_running(tmp_path):
    spec = tmp_path / "long.yaml"
    spec.write_text("scenarios: [ch4-six]\nstrategies: [ellipse]\nseeds: 4\nworkers: 2\nset: {run.max_time: 2000}\n")
    proc = subprocess.Popen([sys.executable, "-m", "swarmshape.cli", "sweep", str(spec), "--quiet"],
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    deadline = time.time() + 300
    workers: list[int] = []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = _spawned_workers(proc.pid)
    assert len(workers) == 2, "the sweep's workers never started"
    time.sleep(2.0)  # let them take their cells
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    deadline = time.time() + 10
    while time.time() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.1)
    assert not any(Path(f"/proc/{w}").exists() for w in workers), "a worker runs on after its sweep stopped"
