"""The vision loop measured over Chapter 7's missions: encoders alone, camera alone, fused, against the truth.

    python experiments/vision_loop.py [--cases "case 4, 4 robots"] [--seeds 3] [--camera noise,synthetic]
                                      [--out experiments/results/vision-loop.json]
    python experiments/vision_loop.py --table experiments/results/vision-loop.json [B.json ...] [--figure F.png]

Each run is ``swarmshape fleet up --simulated`` in real time: the world
publishes the true poses, and the central controller judges three pose
estimates against them at every step (``summary.json``'s
``estimate_error_*`` keys; ``estimates.npz``): odometry from the encoders
after the first camera sight, each camera frame alone, and the vision loop's
fusion that the strategy steers by. ``--camera noise`` is the truth plus the
fleet file's Gaussian noise (0.5 cm, 0.02 rad); ``--camera synthetic``
renders a 1280×720 frame of the true poses and reads it back with the
ArUco/Lucas–Kanade localiser.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fleet_cases import CASES  # noqa: E402

ESTIMATORS = ("encoders", "camera", "fused")
KEYS = ("success", "mission_time", "camera_frames", "camera_robot_frames_missing", "cycle_overruns")


def run_one(label: str, seed: int, camera: str, work: Path) -> dict:
    """One fleet mission; its figures and the per-frame mean error of each estimator [cm]."""
    scenario, extra = CASES[label]
    out = work / f"{scenario}-{seed}-{camera}"
    robots = [a.replace("--agents", "--robots") for a in extra]
    cmd = [sys.executable, "-m", "swarmshape", "fleet", "up", scenario, "--simulated", "--seed", str(seed),
           "--camera", camera, "--out", str(out), "--no-plot", "--quiet", *robots]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {done.stderr.strip().splitlines()[-1:]}")
    s = json.loads((out / "summary.json").read_text())
    row = {k: s.get(k) for k in KEYS}
    row.update({k: v for k, v in s.items() if k.startswith("estimate_")})
    with np.load(out / "estimates.npz") as z:
        row["t"] = z["t"].round(3).tolist()
        for name in ESTIMATORS:
            err = np.hypot(*(z[name][..., :2] - z["truth"][..., :2]).transpose(2, 0, 1)) * 100.0
            row[f"series_{name}_cm"] = err.mean(axis=1).round(4).tolist()
    return row


def _mean(rows: list[dict], key: str) -> float:
    return float(np.mean([r[key] for r in rows if r.get(key) is not None]))


def table(results: dict) -> str:
    head = ("| case | camera | runs | arrived | time [s] | error [cm] encoders: mean / p95 / max | camera | fused "
            "| heading p95 [°] enc / cam / fused | robot-frames missing in frames |")
    lines = [head, "|" + "---|" * 10]
    for key, rows in results.items():
        label, camera = key.split(" | ")
        n = len(rows)
        ok = [r for r in rows if r["success"]]
        time = np.mean([r["mission_time"] for r in ok]) if ok else float("nan")

        cells = [" / ".join(f"{_mean(rows, f'estimate_error_{e}_{q}_cm'):.2f}" for q in ("mean", "p95", "max"))
                 for e in ESTIMATORS]
        heads = " / ".join(f"{_mean(rows, f'estimate_heading_error_{e}_p95_deg'):.1f}" for e in ESTIMATORS)
        miss = sum(r["camera_robot_frames_missing"] for r in rows)
        frames = sum(r["camera_frames"] for r in rows)
        lines.append(f"| {label} | {camera} | {n} | {len(ok)}/{n} | {time:.1f} | {cells[0]} | {cells[1]} | {cells[2]} "
                     f"| {heads} | {miss} in {frames} |")
    return "\n".join(lines)


def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(results)
    fig, axes = plt.subplots(len(keys), 1, figsize=(8, 2.6 * len(keys)), squeeze=False, sharex=True)
    for ax, key in zip(axes[:, 0], keys, strict=True):
        r = results[key][0]  # the first seed
        t = np.asarray(r["t"]) - r["t"][0]
        for name, colour in zip(ESTIMATORS, ("tab:red", "tab:blue", "tab:green"), strict=True):
            ax.plot(t, r[f"series_{name}_cm"], color=colour, lw=1.2, label=name)
        ax.set_ylabel("error [cm]\n(mean over robots)")
        ax.set_title(f"{key} (seed 0)", fontsize=9)
        ax.legend(fontsize=8, loc="upper left")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time since every robot was first seen [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="case 4, 4 robots", help="';'-separated case labels (experiments/fleet_cases.py)")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--camera", default="noise,synthetic")
    ap.add_argument("--out", default="experiments/results/vision-loop.json")
    ap.add_argument("--table", nargs="+", help="print the table (and --figure) of results files; run nothing")
    ap.add_argument("--figure", help="write the error-over-time figure here")
    args = ap.parse_args(argv)
    if args.table:
        results = {k: v for f in args.table for k, v in json.loads(Path(f).read_text()).items()}
    else:
        results = {}
        with tempfile.TemporaryDirectory() as work:
            for label in [c.strip() for c in args.cases.split(";") if c.strip()]:
                for camera in args.camera.split(","):
                    key = f"{label} | {camera}"
                    results[key] = [run_one(label, seed, camera, Path(work)) for seed in range(args.seeds)]
                    print(f"{key}: done", flush=True)
        Path(args.out).write_text(json.dumps(results))
    print(table(results))
    if args.figure:
        figure(results, Path(args.figure))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
