"""Chapter 7's cases in the pure simulator and on a simulated fleet (``swarmshape fleet up``), side by side.

    python experiments/fleet_cases.py [--seeds 5] [--time-scale 1] [--cases ch7-case1-open,...]
                                      [--side both|sim|fleet] [--loss 0.1 --latency 0.1]
                                      [--out experiments/fleet-cases.json]
    python experiments/fleet_cases.py --table A.json [B.json ...]   # one table from runs made apart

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
    "Fig. 7.8 ellipse, 3 robots": ("ch7-arena-350x175", ["--strategy", "ellipse"]),
    "Fig. 7.10 ellipse, 6 robots": ("ch7-arena-390x170", ["--strategy", "ellipse"]),
    "Fig. 7.13 split-merge, 6 robots": ("ch7-arena-390x170", ["--strategy", "split_merge"]),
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
    tag = f"{scenario}{''.join(extra)}-{seed}"
    sim, fleet = work / f"{tag}-sim", work / f"{tag}-fleet"
    base = [sys.executable, "-m", "swarmshape"]
    out = {}
    plot = [] if args.keep else ["--no-plot"]  # kept run directories get their figures
    if args.side in ("both", "sim"):
        _run([*base, "run", scenario, "--seed", str(seed), "--out", str(sim), *plot, "--quiet", *extra])
        out["sim"] = _figures(sim)
    if args.side in ("both", "fleet"):
        robots = [a.replace("--agents", "--robots") for a in extra]
        faults = [a for k in ("loss", "latency") if getattr(args, k) for a in (f"--{k}", str(getattr(args, k)))]
        _run([*base, "fleet", "up", scenario, "--simulated", "--seed", str(seed), "--out", str(fleet), *plot,
              "--quiet", "--time-scale", str(args.time_scale), *robots, *faults])
        out["fleet"] = _figures(fleet)
    return out


def _mean(rows: list[dict], side: str, key: str):
    v = [r[side][key] for r in rows if side in r and r[side][key] is not None]
    return float(np.mean(v)) if v else None


def merge(files: list[str]) -> dict:
    """Runs of several result files joined by case and seed (a sim-only file beside a fleet-only one)."""
    results: dict[str, list] = {}
    for f in files:
        for label, rows in json.loads(Path(f).read_text()).items():
            have = results.setdefault(label, [])
            for k, row in enumerate(rows):
                if k < len(have):
                    have[k].update(row)
                else:
                    have.append(dict(row))
    return results


def _fmt(v, nd=1):
    return "–" if v is None else f"{v:.{nd}f}"


def _contacts(rows: list[dict]) -> str:
    """Contact steps summed over each side's runs: ``agents; obstacles``."""
    def side(name):
        got = [r[name] for r in rows if name in r]
        if not got:
            return "–"
        return f"{sum(g['agent_collisions'] or 0 for g in got)}; {sum(g['obstacle_collisions'] or 0 for g in got)}"
    return f"{side('sim')} / {side('fleet')}"


def table(results: dict) -> str:
    lines = ["| case | success S / F | time [s] S / F | formation error S (mean ± sd) | "
             "formation error F | path [cm] S / F | contact steps S / F (agents; obstacles) | fleet lost / dropped | "
             "cycle p99 [ms] | overruns |",
             "|---|---|---|---|---|---|---|---|---:|---:|"]
    for label, rows in results.items():
        ok_s = sum(bool(r["sim"]["success"]) for r in rows if "sim" in r)
        ok_f = sum(bool(r["fleet"]["success"]) for r in rows if "fleet" in r)
        n_s = sum("sim" in r for r in rows)
        n_f = sum("fleet" in r for r in rows)
        lines.append(
            f"| {label} | {ok_s}/{n_s} / {ok_f}/{n_f} | {_fmt(_mean(rows, 'sim', 'mission_time'))} / "
            f"{_fmt(_mean(rows, 'fleet', 'mission_time'))} | {_fmt(_mean(rows, 'sim', 'formation_error_mean'), 2)} ± "
            f"{_fmt(_mean(rows, 'sim', 'formation_error_sd'), 2)} | {_fmt(_mean(rows, 'fleet', 'formation_error_mean'), 2)}"
            f" ± {_fmt(_mean(rows, 'fleet', 'formation_error_sd'), 2)} | {_fmt(_mean(rows, 'sim', 'path_length_mean'))}"
            f" / {_fmt(_mean(rows, 'fleet', 'path_length_mean'))} | {_contacts(rows)} | "
            f"{_fmt(_mean(rows, 'fleet', 'link_lost'), 0)} / "
            f"{_fmt(_mean(rows, 'fleet', 'link_dropped'), 0)} | {_fmt(_mean(rows, 'fleet', 'cycle_work_p99_ms'))} | "
            f"{_fmt(_mean(rows, 'fleet', 'cycle_overruns'), 0)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--side", choices=("both", "sim", "fleet"), default="both")
    p.add_argument("--table", nargs="+", metavar="JSON", help="print the table of result files and stop")
    p.add_argument("--cases", help="scenarios or case labels, separated by ';' (or by ',' when no ';' is given; "
                                   "default: every case)")
    p.add_argument("--max-seeds-case4", type=int, help="fewer seeds for case 4 (its missions are the longest)")
    p.add_argument("--loss", type=float)
    p.add_argument("--latency", type=float)
    p.add_argument("--out", default="experiments/fleet-cases.json")
    p.add_argument("--keep", metavar="DIR", help="keep every run directory (with its figures) under DIR")
    args = p.parse_args(argv)
    if args.table:
        print(table(merge(args.table)))
        return 0
    wanted = set(args.cases.split(";" if ";" in args.cases else ",")) if args.cases else None
    results: dict[str, list] = {}
    with tempfile.TemporaryDirectory(prefix="swarmshape-cases-") as scratch:
        tmp = args.keep or scratch
        Path(tmp).mkdir(parents=True, exist_ok=True)
        for label, (scenario, extra) in CASES.items():
            if wanted and scenario not in wanted and label not in wanted:
                continue
            seeds = args.seeds
            if scenario == "ch7-case4-complex" and args.max_seeds_case4 is not None:
                seeds = min(seeds, args.max_seeds_case4)
            results[label] = []
            for s in range(seeds):
                results[label].append(run_case(scenario, extra, s, Path(tmp), args))
                Path(args.out).write_text(json.dumps(results, indent=1))  # what ran so far, if it is stopped
            print(label, "done", file=sys.stderr, flush=True)
    Path(args.out).write_text(json.dumps(results, indent=1))
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
