"""Figures 5.9 and 5.10 for the polygon strategy (issue: strategy polygon).

Usage::

    python experiments/fig_polygon.py            # writes docs/results/figures/ch5-*.png

Runs ``ch5-irregular-50`` for seeds 0-9 with ``polygon`` and with ``ellipse``
(``max_aspect: 20, clearance: 0.5``, so the ellipse can enter the same
corridors), then

* Fig. 5.9: unused area (Eq. 5.12) and the nearest-gap width ``b_fs`` over
  time for seed 0 of ``polygon`` (default, and with the looser open-space
  region ``growth: 2.4``), with the correlation per seed and the mean unused
  area where the way is narrow against where it is open;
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

LOOSE = 2.4  # open-space slack of the second Fig. 5.9 panel
NARROW = 6.0  # b_fs below which the way counts as narrow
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

    poly_ts, poly_sum = runs(lambda: PolygonStrategy(route=False))  # the thesis's behaviour: no shared map
    ell_ts, ell_sum = runs(lambda: EllipseStrategy(max_aspect=20.0, clearance=0.5, route=False))
    for name, s in (("polygon", poly_sum), ("ellipse", ell_sum)):
        print(f"{name}: success {int(s['success'].sum())}/10, obstacle collisions {int(s['obstacle_collisions'].sum())},"
              f" agent collisions {int(s['agent_collisions'].sum())}, mission time mean {s['mission_time'].mean():.1f} s")
    # Fig. 5.9: the default open-space slack (growth 1.6) and a loose one (2.4),
    # closer to the thesis's contour, which follows the sensed free space
    loose_ts, loose_sum = runs(lambda: PolygonStrategy(growth=LOOSE, route=False))
    print(f"polygon growth {LOOSE}: success {int(loose_sum['success'].sum())}/10, collisions "
          f"{int(loose_sum['obstacle_collisions'].sum() + loose_sum['agent_collisions'].sum())}, "
          f"mission time mean {loose_sum['mission_time'].mean():.1f} s")
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=False)
    for ax, (label, ts) in zip(axes, (("growth 1.6 (default)", poly_ts), (f"growth {LOOSE}", loose_ts)), strict=True):
        s0 = ts[ts["seed"] == 0]
        ax.plot(s0["t"], s0["unused_area"], color="tab:red", label="unused area UA (Eq. 5.12)")
        ax.set_ylabel("unused area [unit²]")
        ax2 = ax.twinx()
        ax2.plot(s0["t"], s0["b_fs"], color="tab:blue", lw=1.0, label="nearest-gap width b_fs")
        ax2.set_ylabel("b_fs [unit]")
        ax.set_title(f"ch5-irregular-50 · polygon {label} · seed 0", fontsize=9)
        corr = [g[["unused_area", "b_fs"]].dropna().corr().iloc[0, 1] for _, g in ts.groupby("seed")]
        narrow = ts.loc[ts["b_fs"] < NARROW, "unused_area"].mean()
        open_ = ts.loc[ts["b_fs"].isna() | (ts["b_fs"] >= 2 * NARROW), "unused_area"].mean()
        print(f"Fig. 5.9 {label}: corr(unused area, b_fs) per seed {np.round(corr, 2).tolist()}, "
              f"mean {np.nanmean(corr):.3f}; mean unused area where b_fs < {NARROW}: {narrow:.1f}, "
              f"where no gap or b_fs >= {2 * NARROW}: {open_:.1f}")
    axes[-1].set_xlabel("t [s]")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "ch5-unused-area-vs-gap.png", dpi=130)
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
