"""Summarise the ch4-maze-80 acceptance sweeps (issue: strategy ellipse) as a Markdown table.

Usage::

    for f in experiments/ch4-maze-80-*.yaml; do swarmshape sweep $f; done
    python experiments/report_ellipse.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).parent
NOMINAL = math.pi * 0.5**2 * 50 / 0.68  # initial area of the 50-agent region, unit²
THESIS = {"fail0": 57.65, "fail5": 55.19, "fail10": 52.56, "fail20": 47.80}


def main() -> None:
    rows = []
    for tag, frac in (("fail0", 0.0), ("fail5", 0.05), ("fail10", 0.10), ("fail20", 0.20), ("noise", 0.0)):
        path = HERE / f"ch4-maze-80-{tag}.parquet"
        if not path.exists():
            continue
        df = pd.read_parquet(path)
        ok = df[df["status"] == "ok"]
        expect = NOMINAL * (1 - frac)
        final = ok["region_area_final"].to_numpy(float)
        rows.append(
            {
                "case": tag,
                "runs": len(df),
                "success": int(ok["success"].sum()),
                "obstacle collisions": int(ok["obstacle_collisions"].sum()),
                "agent collisions": int(ok["agent_collisions"].sum()),
                "failed (injected)": int(ok["failed_agents"].sum()),
                "detected": int(ok["failures_detected"].sum()),
                "final area mean": float(np.mean(final)),
                "(1-f) x nominal": expect,
                "max |final/expected - 1|": float(np.max(np.abs(final / expect - 1))),
                "thesis area": THESIS.get(tag, float("nan")),
                "area COV (max over runs)": float(ok["region_area_cov"].fillna(0).max()),
                "TVI min": float(ok["tvi"].min()),
                "mission time mean [s]": float(ok["mission_time"].mean()),
                "wall time mean [s]": float(ok["wall_time"].mean()),
            }
        )
    table = pd.DataFrame(rows).set_index("case").T
    print("| metric | " + " | ".join(table.columns) + " |")
    print("|---|" + "---:|" * len(table.columns))
    for metric, vals in table.iterrows():
        cells = [f"{v:.4g}" if isinstance(v, float) else str(v) for v in vals]
        print(f"| {metric} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
