"""Tables 6.2 and 6.3 for ``split_merge`` (issue: strategy split_merge) and the Chapter 6 figures.

Usage::

    swarmshape sweep experiments/ch6-table-6-2.yaml
    swarmshape sweep experiments/ch6-table-6-3.yaml
    swarmshape sweep experiments/ch6-table-6-3-tol14.yaml   # optional: the same runs, 14 m goal tolerance
    python experiments/report_split_merge.py            # tables (Markdown) on stdout
    python experiments/report_split_merge.py --figures  # also docs/results/figures/ch6-*.png

Per N: runs, successes, collisions, splits/merges, and the Table 6.2/6.3
statistics (mean, std, COV, Q1, Q3, IQR, median, max, min) of the mission
time, of the wall time and of the structural density (Eq. 6.25), with the
thesis's mean execution times beside ours.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from swarmshape.experiments import describe

HERE = Path(__file__).parent
FIGURES = HERE.parent / "docs" / "results" / "figures"
#: thesis mean execution time (s) per N: Table 6.2 (scenario 1); Table 6.3 is read from Fig. 6.18 only at 1,000
THESIS_62 = {50: 43.18, 100: 58.69, 250: 124.95, 500: 237.41, 1000: 461.52}


def table(path: Path, thesis: dict[int, float] | None) -> str:
    df = pd.read_parquet(path)
    ok = df[df["status"] == "ok"]
    lines = [
        "| N | runs | success | agents arrived mean (min) | obstacle / agent collisions | splits | merges | "
        "mission time mean (std, COV) | Q1 / median / Q3 | min / max | thesis mean | wall time mean (max) | "
        "structural density 6.25 |",
        "|---:|---:|---:|---|---|---:|---:|---|---|---|---:|---|---:|",
    ]
    for n, g in ok.groupby("agents"):
        mt = describe(g.loc[g["success"], "mission_time"].to_numpy(float))
        wt = describe(g["wall_time"].to_numpy(float))
        sd = g["structural_density_6_25_mean"].to_numpy(float).mean()
        th = f"{thesis[int(n)]:.2f}" if thesis and int(n) in thesis else "–"
        arrived = g["reached_fraction"].to_numpy(float)
        if g["success"].any():
            times = (f"{mt['mean']:.1f} ({mt['std']:.2f}, {mt['cov']:.3f}) | "
                     f"{mt['q1']:.1f} / {mt['median']:.1f} / {mt['q3']:.1f} | {mt['min']:.1f} / {mt['max']:.1f}")
        else:
            times = "– | – | –"  # no run succeeded: no mission time
        lines.append(
            f"| {int(n)} | {len(g)} | {int(g['success'].sum())} | {100 * arrived.mean():.1f} % "
            f"({100 * arrived.min():.1f} %) | {int(g['obstacle_collisions'].sum())} / "
            f"{int(g['agent_collisions'].sum())} | {g['splits'].mean():.1f} | {g['merges'].mean():.1f} | "
            f"{times} | {th} | {wt['mean']:.1f} s ({wt['max']:.1f} s) | {sd:.4f} |"
        )
    errors = df[df["status"] != "ok"]
    if len(errors):
        lines.append(f"\n{len(errors)} cells failed: " + "; ".join(errors["error"].astype(str).unique()[:3]))
    return "\n".join(lines)


def figures() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from swarmshape import Simulation, load_scenario

    FIGURES.mkdir(parents=True, exist_ok=True)
    for name in ("ch6-three-targets-100", "ch6-split-rejoin-40", "ch6-dynamic-targets"):
        # the thesis's behaviour: no shared map (docs/interpretation.md, "Navigating the unknown")
        res = Simulation(load_scenario(name, ["controller.params.route=false"]), seed=0).run()
        s = res.summary
        print(f"{name} seed 0: success {s['success']} at {s['mission_time']} s, collisions "
              f"{s['obstacle_collisions']} / {s['agent_collisions']}, splits {s['splits']}, merges {s['merges']}, "
              f"wall {s['wall_time']:.1f} s")
        for kind in ("trajectory", "region"):
            fig = res.plot(kind)
            fig.savefig(FIGURES / f"{name}-{kind}.png", dpi=110)
            plt.close(fig)


def main() -> None:
    for tag, label, thesis in (("6-2", "Table 6.2 (scenario 1, ch6-split-rejoin-40)", THESIS_62),
                               ("6-3", "Table 6.3 (scenario 2, ch6-dynamic-targets)", None),
                               ("6-3-tol14", "Table 6.3's runs with a 14 m goal tolerance (N = 250, 1,000)", None)):
        path = HERE / f"ch6-table-{tag}.parquet"
        if path.exists():
            print(f"### {label}\n")
            print(table(path, thesis))
            print()
    if "--figures" in sys.argv:
        figures()


if __name__ == "__main__":
    main()
