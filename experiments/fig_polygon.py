"""Figures 5.9 and 5.10 for the polygon strategy (issue: strategy polygon).

Usage::

    python experiments/fig_polygon.py            # writes docs/results/figures/ch5-*.png

Runs ``ch5-irregular-50`` for seeds 0-9 with ``polygon`` and with ``ellipse``
(``max_aspect: 20, clearance: 0.5``, so the ellipse can enter the same
corridors), then

* Fig. 5.9: unused area (Eq. 5.12) and the nearest-gap width ``b_fs`` over
  time for seed 0 of ``polygon``;
* Fig. 5.10: structural density (Eq. 5.13) against the normalised obstacle
  density (fraction of rays that hit), binned over all recorded steps of the
  10 seeds, polygon beside ellipse; the binned table is printed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from swarmshape import Simulation, load_scenario  # noqa: E402
from swarmshape.control.ellipse import EllipseStrategy  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs" / "results" / "figures"


def runs(strategy_factory, seeds=range(10)):
    frames = []
    summaries = []
    for seed in seeds:
        res = Simulation(load_scenario("ch5-irregular-50"), strategy_factory(), seed=seed).run()
        ts = res.timeseries.copy()
        ts["seed"] = seed
        frames.append(ts)
        summaries.append(res.summary)
    return pd.concat(frames, ignore_index=True), pd.DataFrame(summaries)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    from swarmshape.control.polygon import PolygonStrategy

    poly_ts, poly_sum = runs(PolygonStrategy)
    ell_ts, ell_sum = runs(lambda: EllipseStrategy(max_aspect=20.0, clearance=0.5))
    for name, s in (("polygon", poly_sum), ("ellipse", ell_sum)):
        print(f"{name}: success {int(s['success'].sum())}/10, obstacle collisions {int(s['obstacle_collisions'].sum())},"
              f" agent collisions {int(s['agent_collisions'].sum())}, mission time mean {s['mission_time'].mean():.1f} s")
    # Fig. 5.9
    s0 = poly_ts[poly_ts["seed"] == 0]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(s0["t"], s0["unused_area"], color="tab:red", label="unused area UA (Eq. 5.12)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("unused area [unit²]")
    ax2 = ax.twinx()
    ax2.plot(s0["t"], s0["b_fs"], color="tab:blue", lw=1.0, label="nearest-gap width b_fs")
    ax2.set_ylabel("b_fs [unit]")
    fig.legend(loc="upper right", fontsize=8)
    ax.set_title("ch5-irregular-50 · polygon · seed 0")
    fig.tight_layout()
    fig.savefig(OUT / "ch5-unused-area-vs-gap.png", dpi=130)
    both = s0[["unused_area", "b_fs"]].dropna()
    print(f"Fig. 5.9 (seed 0): corr(unused area, b_fs) = {both.corr().iloc[0, 1]:.3f} over {len(both)} steps")
    # Fig. 5.10
    bins = np.linspace(0, 0.5, 11)
    rows = []
    for name, ts in (("polygon", poly_ts), ("ellipse", ell_ts)):
        k = np.digitize(ts["obstacle_density"], bins) - 1
        for b in range(len(bins) - 1):
            sel = ts["structural_density_5_13"][k == b]
            if len(sel) >= 5:
                rows.append({"strategy": name, "obstacle density": f"{bins[b]:.2f}-{bins[b + 1]:.2f}",
                             "mid": 0.5 * (bins[b] + bins[b + 1]), "structural density (5.13)": sel.mean(),
                             "steps": len(sel)})
    table = pd.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, g in table.groupby("strategy"):
        ax.plot(g["mid"], g["structural density (5.13)"], "o-", label=name)
    ax.set_xlabel("normalised obstacle density (fraction of rays that hit)")
    ax.set_ylabel("structural density (Eq. 5.13)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("ch5-irregular-50, 10 seeds")
    fig.tight_layout()
    fig.savefig(OUT / "ch5-density-vs-obstacles.png", dpi=130)
    print(table.drop(columns="mid").to_string(index=False, float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
