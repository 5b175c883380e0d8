"""Figures 3.15–3.19 and 3.21 for the tuned ``apf`` (issue: metaheuristic gain tuning).

Usage::

    python experiments/fig_apf.py      # writes docs/results/figures/ch3-*.png

Runs ``ch3-open-40`` (seed 0) with fixed gains and with every tuner (the
BFO family with the sweeps' settings: 20 bacteria, tuning every 5 steps) and
draws

* the gains of agent 0 over time, one panel per gain (Figs. 3.15–3.18);
* the formation error (Eq. 7.1) with the fraction of agents sensing an
  obstacle (Fig. 3.19);
* λ_min of the neighbour distance matrix (Eqs. 3.26–3.27) over time (Fig. 3.21).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from swarmshape import Simulation, load_scenario  # noqa: E402
from swarmshape.control.apf import APFStrategy  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs" / "results" / "figures"
RUNS = {
    "fixed": {},
    "PSO": {"tuner": "pso"},
    "BAT": {"tuner": "bat"},
    "BG": {"tuner": "bfo", "tuner_params": {"bacteria": 20}, "tune_every": 5},
    "BGPSO": {"tuner": "bgpso", "tuner_params": {"bacteria": 20}, "tune_every": 5},
    "PSOABG": {"tuner": "psoabg", "tuner_params": {"bacteria": 20}, "tune_every": 5},
}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    series = {}
    for label, params in RUNS.items():
        # the thesis's pure model (no safety filter, no route, Θ_i's v̄_i of Eq. 3.3), as Chapter 3 measured it
        res = Simulation(load_scenario("ch3-open-40"),
                         APFStrategy(**params, safety=False, route=False, arrival_consensus=False,
                                     velocity_consensus="now"), seed=0).run()
        s = res.summary
        print(f"{label}: success {s['success']} at {s['mission_time']} s, CI {s['cohesion_index_mean']:.3f}, "
              f"path {s['path_length_mean']:.1f}, wall {s['wall_time']:.1f} s", flush=True)
        series[label] = res.timeseries
    fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    for ax, (g, title) in zip(axes, (("k_a", "attraction gain k_a (Fig. 3.15)"), ("k_r", "repulsion gain k_r (Fig. 3.16)"),
                                     ("k_v", "velocity gain k_v (Fig. 3.17)"),
                                     ("k_oa", "obstacle-avoidance gain k_OA (Fig. 3.18)")), strict=True):
        for label, ts in series.items():
            if f"{g}_0" in ts:
                ax.plot(ts["t"], ts[f"{g}_0"], lw=0.9, label=label)
        ax.set_ylabel(g)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=5)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(OUT / "ch3-gains-agent0.png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(len(series), 1, figsize=(7, 1.6 * len(series)), sharex=True)
    for ax, (label, ts) in zip(axes, series.items(), strict=True):
        ax.plot(ts["t"], ts["formation_error_7_1"], lw=1.0, label="formation error (7.1)")
        ax.plot(ts["t"], ts["sensed_fraction"], lw=0.8, alpha=0.8, label="agents sensing an obstacle")
        ax.set_ylim(-0.02, 1.05)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("sensed obstacles vs formation change (Fig. 3.19)", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "ch3-formation-vs-sensed.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for label, ts in series.items():
        ax.plot(ts["t"], ts["lambda_min"], lw=0.9, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("λ_min (Eqs. 3.26–3.27)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("ch3-open-40, seed 0 (Fig. 3.21)", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "ch3-lambda-min.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
