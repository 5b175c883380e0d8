"""Tables 3.4 and 3.5 for the tuned ``apf`` (issue: metaheuristic gain tuning).

Usage::

    for t in none pso bat bfo bgpso psoabg; do swarmshape sweep experiments/ch3-tuner-$t.yaml; done
    python experiments/report_apf.py

Prints, per tuner, the gains' mean and std over all agents and tunings
(Table 3.4) and the cohesion index (mean, COV), success rate and mean path
length (Table 3.5), with the thesis's values beside ours, plus mission time,
tuning time per step and wall time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).parent
ORDER = ["none", "pso", "bat", "bfo", "bgpso", "psoabg"]
LABEL = {"none": "fixed gains", "pso": "PSO", "bat": "BAT", "bfo": "BG (BFO)", "bgpso": "BGPSO", "psoabg": "PSOABG"}
#: Table 3.4: (k_a, k_r, k_v, k_OA) mean and std
THESIS_34 = {
    "bfo": ((8.8, 0.22), (8.97, 0.48), (0.36, 1.03), (0.19, 0.43)),
    "pso": ((3.03, 0.5), (4.95, 2.26), (1.05, 1.20), (4.6, 7.09)),
    "bat": ((4.4, 0.09), (6.64, 0.42), (0.31, 0.52), (2.5, 0.87)),
    "bgpso": ((3.8, 0.5), (2.75, 2.71), (2.41, 2.63), (6.37, 9.91)),
    "psoabg": ((8.02, 1.42), (8.20, 1.83), (0.99, 2.15), (1.68, 4.52)),
}
#: Table 3.5: CI mean, CI COV, success rate, mean path length
THESIS_35 = {"bfo": (0.97, 0.01, 0.52, 67.94), "pso": (0.57, 0.21, 1.0, 53.97), "bat": (0.95, 0.02, 0.993, 55.82),
             "bgpso": (0.53, 0.21, 1.0, 54.73), "psoabg": (0.82, 0.08, 0.985, 63.75)}


def load() -> dict[str, pd.DataFrame]:
    out = {}
    for t in ORDER:
        p = HERE / f"ch3-tuner-{t}.parquet"
        if p.exists():
            df = pd.read_parquet(p)
            out[t] = df[df["status"] == "ok"]
    return out


def main() -> None:
    runs = load()
    print("### Table 3.4: tuned gains, mean ± std over all agents and tunings (thesis in brackets)\n")
    print("| tuner | runs | k_a | k_r | k_v | k_OA |")
    print("|---|---:|---|---|---|---|")
    for t, df in runs.items():
        if t == "none":
            continue
        cells = []
        for k, g in enumerate(("k_a", "k_r", "k_v", "k_oa")):
            # pooled over runs: mean of means; std from the pooled second moment
            m = df[f"gain_{g}_mean"].to_numpy(float)
            s = df[f"gain_{g}_std"].to_numpy(float)
            mean = float(np.mean(m))
            std = float(np.sqrt(np.mean(s**2 + m**2) - mean**2))
            th = THESIS_34.get(t)
            cells.append(f"{mean:.2f} ± {std:.2f}" + (f" ({th[k][0]} ± {th[k][1]})" if th else ""))
        print(f"| {LABEL[t]} | {len(df)} | " + " | ".join(cells) + " |")
    print("\n### Table 3.5: cohesion index, success rate, path length (thesis in brackets)\n")
    print("| tuner | runs | CI mean | CI COV | success | path length | mission time | time per tuning | wall time |")
    print("|---|---:|---|---|---|---|---:|---:|---:|")
    for t, df in runs.items():
        th = THESIS_35.get(t)
        ci = df["cohesion_index_mean"].mean()
        cov = df["cohesion_index_cov"].mean()
        succ = df["success"].mean()
        path = df["path_length_mean"].mean()
        mt = df.loc[df["success"], "mission_time"].mean()
        tps = f"{df['tune_time_per_step'].mean() * 1e3:.1f} ms" if "tune_time_per_step" in df else "–"
        wall = df["wall_time"].mean()

        def b(k, fmt, th=th):
            return f" ({fmt.format(th[k])})" if th else ""

        print(f"| {LABEL[t]} | {len(df)} | {ci:.3f}{b(0, '{:.2f}')} | {cov:.3f}{b(1, '{:.2f}')} | "
              f"{succ:.0%}{b(2, '{:.1%}')} | {path:.1f}{b(3, '{:.2f}')} | {mt:.1f} s | "
              f"{tps} | {wall:.1f} s |")
    print("\n### Contacts and failures\n")
    print("| tuner | obstacle / agent contact steps (all runs) | runs with contacts | failed seeds (fraction arrived) |")
    print("|---|---|---:|---|")
    for t, df in runs.items():
        fails = df[~df["success"].astype(bool)]
        listed = ", ".join(f"{int(r.seed)} ({r.reached_fraction:.2f})" for r in fails.itertuples()) or "none"
        touched = int(((df["obstacle_collisions"] > 0) | (df["agent_collisions"] > 0)).sum())
        print(f"| {LABEL[t]} | {int(df['obstacle_collisions'].sum())} / {int(df['agent_collisions'].sum())} | "
              f"{touched} | {listed} |")
    if "bfo" in runs and "pso" in runs:
        print("\n### The thesis's claims, tested on these runs\n")
        ci = {t: runs[t]["cohesion_index_mean"] for t in runs}
        sr = {t: runs[t]["success"].astype(float) for t in runs}
        for a, b_ in (("bat", "bfo"), ("bat", "pso"), ("pso", "bfo")):
            if a in ci and b_ in ci:
                print(f"* CI {LABEL[a]} − {LABEL[b_]}: {ci[a].mean() - ci[b_].mean():+.3f} "
                      f"(95 % CI of the difference ± {1.96 * np.hypot(ci[a].sem(), ci[b_].sem()):.3f}); "
                      f"success {sr[a].mean():.0%} vs {sr[b_].mean():.0%}")


if __name__ == "__main__":
    main()
