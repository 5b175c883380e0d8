"""Chapter 7's cases in the pure simulator and on a simulated fleet (``swarmshape fleet up``), side by side.

    python experiments/fleet_cases.py [--seeds 5] [--time-scale 2] [--cases ch7-case1-open,...]
                                      [--loss 0.1 --latency 0.1] [--out experiments/fleet-cases.json]

For each case and seed: one ``swarmshape run`` and one ``swarmshape fleet up
--simulated`` of the same scenario, strategy and seed; the figures of
Tables 7.1-7.3 (time, formation error of Eq. 7.1 as mean and sd over the
recorded frames, mean path length in cm) plus the fleet's link and cycle
figures. Prints a Markdown table of means over the seeds and writes every
run's figures as JSON. Each fleet mission runs in (fleet) real time divided
by ``--time-scale``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

#: (label, scenario, extra arguments) of Chapter 7's cases.
CASES = {
    "case 1, 3 robots": ("ch7-case1-open", []),
    "case 2, 3 robots": ("ch7-case2-static", []),
    "case 2, 4 robots": ("ch7-case2-static", ["--agents", "4"]),
    "case 3, 4 robots": ("ch7-case3-dynamic", []),
    "case 4, 4 robots": ("ch7-case4-complex", []),
}

KEYS = ("success", "mission_time", "sim_time", "path_length_mean", "obstacle_collisions", "agent_collisions",
        "wall_time", "link_messages", "link_lost", "link_dropped", "link_injected_loss", "link_latency_p50_ms",
        "link_latency_p99_ms", "cycle_work_p50_ms", "cycle_work_p99_ms", "cycle_overruns", "cycle_steps")


def _figures(run_dir: Path) -> dict:
    s = json.loads((run_dir / "summary.json").read_text())
    out = {k: s.get(k) for k in KEYS}
    fe = pd.read_parquet(run_dir / "timeseries.parquet")["formation_error_7_1"].to_numpy(dtype=float)
    fe = fe[np.isfinite(fe)]
    out["formation_error_mean"] = float(fe.mean()) if len(fe) else None
    out["formation_error_sd"] = float(fe.std()) if len(fe) else None
    return out


def _run(cmd: list[str]) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {done.stderr.strip().splitlines()[-1:]}")


def run_case(scenario: str, extra: list[str], seed: int, work: Path, args) -> dict:
    sim, fleet = work / f"{scenario}-{seed}-sim", work / f"{scenario}-{seed}-fleet"
    base = [sys.executable, "-m", "swarmshape"]
    _run([*base, "run", scenario, "--seed", str(seed), "--out", str(sim), "--no-plot", "--quiet", *extra])
    robots = ["--robots", extra[1]] if extra[:1] == ["--agents"] else []
    faults = [a for k in ("loss", "latency") if getattr(args, k) for a in (f"--{k}", str(getattr(args, k)))]
    _run([*base, "fleet", "up", scenario, "--simulated", "--seed", str(seed), "--out", str(fleet), "--no-plot",
          "--quiet", "--time-scale", str(args.time_scale), *robots, *faults])
    return {"sim": _figures(sim), "fleet": _figures(fleet)}


def _mean(rows: list[dict], side: str, key: str):
    v = [r[side][key] for r in rows if r[side][key] is not None]
    return float(np.mean(v)) if v else None


def _fmt(v, nd=1):
    return "–" if v is None else f"{v:.{nd}f}"


def table(results: dict) -> str:
    lines = ["| case | runs | success S / F | time [s] S / F | formation error S (mean ± sd) | "
             "formation error F | path [cm] S / F | fleet lost / dropped | cycle p99 [ms] | overruns |",
             "|---|---:|---|---|---|---|---|---|---:|---:|"]
    for label, rows in results.items():
        ok_s = sum(bool(r["sim"]["success"]) for r in rows)
        ok_f = sum(bool(r["fleet"]["success"]) for r in rows)
        lines.append(
            f"| {label} | {len(rows)} | {ok_s} / {ok_f} | {_fmt(_mean(rows, 'sim', 'mission_time'))} / "
            f"{_fmt(_mean(rows, 'fleet', 'mission_time'))} | {_fmt(_mean(rows, 'sim', 'formation_error_mean'), 2)} ± "
            f"{_fmt(_mean(rows, 'sim', 'formation_error_sd'), 2)} | {_fmt(_mean(rows, 'fleet', 'formation_error_mean'), 2)}"
            f" ± {_fmt(_mean(rows, 'fleet', 'formation_error_sd'), 2)} | {_fmt(_mean(rows, 'sim', 'path_length_mean'))}"
            f" / {_fmt(_mean(rows, 'fleet', 'path_length_mean'))} | {_fmt(_mean(rows, 'fleet', 'link_lost'), 0)} / "
            f"{_fmt(_mean(rows, 'fleet', 'link_dropped'), 0)} | {_fmt(_mean(rows, 'fleet', 'cycle_work_p99_ms'))} | "
            f"{_fmt(_mean(rows, 'fleet', 'cycle_overruns'), 0)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--time-scale", type=float, default=2.0)
    p.add_argument("--cases", help="comma-separated labels' scenarios (default: all)")
    p.add_argument("--loss", type=float)
    p.add_argument("--latency", type=float)
    p.add_argument("--out", default="experiments/fleet-cases.json")
    args = p.parse_args(argv)
    wanted = set(args.cases.split(",")) if args.cases else None
    results: dict[str, list] = {}
    with tempfile.TemporaryDirectory(prefix="swarmshape-cases-") as tmp:
        for label, (scenario, extra) in CASES.items():
            if wanted and scenario not in wanted:
                continue
            results[label] = [run_case(scenario, extra, s, Path(tmp), args) for s in range(args.seeds)]
            print(label, "done", file=sys.stderr, flush=True)
    Path(args.out).write_text(json.dumps(results, indent=1))
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
