"""Tables of docs/results/robustness.md from a robustness sweep table.

    swarmshape sweep experiments/robustness-quick.yaml
    python experiments/report_robustness.py experiments/robustness-quick.parquet
    python experiments/report_robustness.py experiments/route-quick.parquet --beside experiments/route-quick-straight.parquet

Prints Markdown: success per strategy and family, per strategy and swarm
size, contacts and mission times, and every failed run put in a named class.
``--beside OTHER`` adds success in both tables side by side over the cells
both hold (the same map, strategy, size and seed). ``--limit-per-route F``
judges success again as if every run had been given ``max(60 s, F ×
route_length / 1 m/s)`` (a shorter time limit than the table's: generated
maps run at the schema's 1 m/s; a run is the same up to its limit, so the
runs that arrived within it are the successes under it).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

#: outcome classes of a run, in the order the report lists them
CLASSES = (
    "success",
    "error: no passable map or the run failed",
    "none arrived",
    "some arrived, the rest did not",
    "all arrived but not at every target",
)
#: Metres the working agents moved on average in a run's last 10 s above which a failed run was still travelling.
MOVING = 1.0


def outcome(row) -> str:
    """The named class of one run; a failed one says whether the swarm still moved at the end."""
    if row.get("status") != "ok":
        return CLASSES[1]
    if bool(row["success"]):
        return CLASSES[0]
    if row.get("late"):  # judged under a shorter limit than the run had (--limit-per-route)
        return "arrived after the shorter time limit"
    rf = float(row["reached_fraction"] or 0.0)
    base = CLASSES[2] if rf <= 0.0 else CLASSES[3] if rf < 1.0 else CLASSES[4]
    motion = row.get("motion_last_10s_mean")
    if motion is None or not np.isfinite(motion):
        return base
    return f"{base}: {'still moving at the time limit' if motion >= MOVING else 'standing still at the end'}"


def _rate(s: pd.Series) -> str:
    return f"{int(s.sum())}/{len(s)}"


def success_table(df: pd.DataFrame, by: str) -> str:
    """Success k/n per strategy (rows) and ``by`` (columns), with the total."""
    piv = df.pivot_table(index="strategy", columns=by, values="ok_success", aggfunc=_rate)
    piv["all"] = df.groupby("strategy")["ok_success"].agg(_rate)
    lines = ["| strategy | " + " | ".join(str(c) for c in piv.columns) + " |",
             "|---|" + "---:|" * len(piv.columns)]
    for strat, row in piv.iterrows():
        lines.append(f"| `{strat}` | " + " | ".join(str(v) if isinstance(v, str) else "–" for v in row) + " |")
    return "\n".join(lines)


def detail_table(df: pd.DataFrame) -> str:
    """Per strategy and family: success, reached fraction, contacts, mission time."""
    lines = ["| strategy | family | runs | success | reached (mean) | obstacle contacts | agent contacts "
             "| mission time mean (s) |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    ok = df[df["status"] == "ok"]
    for (strat, fam), g in df.groupby(["strategy", "scenario"]):
        o = ok[(ok["strategy"] == strat) & (ok["scenario"] == fam)]
        mt = o.loc[o["success"].astype(bool), "mission_time"]
        lines.append(
            f"| `{strat}` | {fam} | {len(g)} | {int(g['ok_success'].sum())} | "
            f"{o['reached_fraction'].mean():.2f} | {int(o['obstacle_collisions'].sum())} | "
            f"{int(o['agent_collisions'].sum())} | {f'{mt.mean():.1f}' if len(mt) else '–'} |" if len(o) else
            f"| `{strat}` | {fam} | {len(g)} | 0 | – | – | – | – |")
    return "\n".join(lines)


def class_table(df: pd.DataFrame) -> str:
    """Every failed run in a named class, per strategy and family."""
    failed = df[df["outcome"] != CLASSES[0]]  # every class but success
    if failed.empty:
        return "No failed runs."
    counts = failed.groupby(["strategy", "scenario", "outcome"]).size()
    lines = ["| strategy | family | class | runs | swarm sizes |", "|---|---|---|---:|---|"]
    for (strat, fam, cls), n in counts.items():
        sizes = sorted(failed[(failed["strategy"] == strat) & (failed["scenario"] == fam)
                              & (failed["outcome"] == cls)]["agents"].unique().tolist())
        lines.append(f"| `{strat}` | {fam} | {cls} | {n} | {', '.join(map(str, sizes))} |")
    return "\n".join(lines)


def contact_runs(df: pd.DataFrame) -> str:
    ok = df[df["status"] == "ok"]
    bad = ok[(ok["obstacle_collisions"] > 0) | (ok["agent_collisions"] > 0)]
    if bad.empty:
        return "No run had an obstacle or an agent contact."
    lines = ["| strategy | family | agents | seed | obstacle contacts | agent contacts | min agent distance (m) |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for _, r in bad.sort_values(["strategy", "scenario", "agents", "seed"]).iterrows():
        lines.append(f"| `{r['strategy']}` | {r['scenario']} | {r['agents']} | {r['seed']} | "
                     f"{int(r['obstacle_collisions'])} | {int(r['agent_collisions'])} | "
                     f"{r['min_agent_distance']:.3f} |")
    return "\n".join(lines)


KEYS = ["scenario", "strategy", "agents", "seed"]


def beside_table(df: pd.DataFrame, other: pd.DataFrame, names: tuple[str, str]) -> str:
    """Success of two tables per strategy and family over their common cells, and the cells that differ."""
    both = df[KEYS + ["ok_success"]].merge(other[KEYS + ["ok_success"]], on=KEYS, suffixes=("_a", "_b"))
    lines = [f"{len(both)} cells in both tables\n",
             f"| strategy | family | {names[0]} | {names[1]} | only {names[0]} | only {names[1]} |",
             "|---|---|---:|---:|---:|---:|"]
    groups = list(both.groupby(["strategy", "scenario"])) + [(("all", "all"), both)]
    for (strat, fam), g in groups:
        a, b = g["ok_success_a"], g["ok_success_b"]
        lines.append(f"| `{strat}` | {fam} | {_rate(a)} | {_rate(b)} | {int((a & ~b).sum())} | "
                     f"{int((b & ~a).sum())} |")
    return "\n".join(lines)


def _load(path: str, limit_per_route: float | None = None) -> pd.DataFrame:
    df = pd.read_parquet(path)
    df["ok_success"] = (df["status"] == "ok") & df["success"].fillna(False).astype(bool)
    if limit_per_route is not None:
        from swarmshape.maps import MIN_MAX_TIME

        limit = np.maximum(MIN_MAX_TIME, np.round(limit_per_route * df["route_length"].to_numpy(float), 1))
        within = df["mission_time"].to_numpy(float) <= limit + 1e-9
        df["late"] = df["ok_success"] & ~within
        df["ok_success"] &= within
        df["success"] = df["ok_success"]
        df.loc[~within, "mission_time"] = np.nan
    df["outcome"] = [outcome(r) for r in df.to_dict("records")]
    return df


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("table", help="the sweep's Parquet table")
    ap.add_argument("--beside", help="a second sweep table over the same cells (e.g. the route off)")
    ap.add_argument("--limit-per-route", type=float, metavar="F",
                    help="judge this table's runs under a time limit of F x the route at 1 m/s (at least 60 s)")
    args = ap.parse_args(argv)
    df = _load(args.table, args.limit_per_route)
    seeds = df.groupby(["scenario", "strategy", "agents"])["seed"].nunique()
    print(f"{len(df)} runs; maps per family, strategy and size: {int(seeds.min())}–{int(seeds.max())} "
          f"(seeds {int(df['seed'].min())}–{int(df['seed'].max())})\n")
    print("### Success by family\n")
    print(success_table(df, "scenario"), "\n")
    print("### Success by swarm size\n")
    print(success_table(df, "agents"), "\n")
    print("### Per strategy and family\n")
    print(detail_table(df), "\n")
    print("### Failure classes\n")
    print(class_table(df), "\n")
    print("### Runs with contacts\n")
    print(contact_runs(df))
    if args.beside:
        print(f"\n### Beside {args.beside}\n")
        print(beside_table(df, _load(args.beside), ("this", "beside")))
    errors = df[df["status"] != "ok"]
    if len(errors):
        print("\n### Errors\n")
        for _, r in errors.iterrows():
            print(f"- {r['scenario']} `{r['strategy']}` N={r['agents']} seed {r['seed']}: {r['error']}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
