"""Digest a fixed set of missions (summaries and hashes of every array) to compare two versions bit for bit.

Usage::

    python experiments/compare_runs.py digest before.json     # with one version installed or on PYTHONPATH
    python experiments/compare_runs.py digest after.json      # with the other
    python experiments/compare_runs.py digest after.json route=false   # strategy parameters for every case
    python experiments/compare_runs.py compare before.json after.json

Strategy parameters (``NAME=VALUE``, YAML values) are given to every case's
strategy that accepts them (``route=false``: the thesis's behaviour, to
compare with a version from before the route existed).

The missions cover every strategy and the apf tuners; wall-clock figures
(``wall_time`` and each strategy's ``timing_keys``) are left out of the comparison.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from swarmshape import Simulation, load_scenario

HERE = Path(__file__).resolve().parent
#: summary keys measured on the wall clock
TIMING = {"wall_time", "tune_time", "tune_time_per_step"}

CASES = [
    ("ch3-open-40", "apf", 0, 60, []),
    ("ch3-open-40", "apf", 1, 20, ["controller.params.tuner=bat"]),
    ("ch3-open-40", "gathering", 0, 40, []),
    ("ch3-open-40", "binary_bat", 0, 20, []),
    ("ch4-six", None, 0, 80, []),
    ("ch4-maze-80", "ellipse", 2, 120, []),
    ("experiments/ch4-maze-80-fail10.yaml", None, 0, 120, []),
    ("ch5-irregular-50", "polygon", 0, 80, []),
    ("ch6-split-rejoin-40", "split_merge", 0, 120, []),
    ("ch6-three-targets-100", "split_merge", 1, 150, []),
    ("ch6-dynamic-targets", "split_merge", 0, 100, []),
    ("ch7-arena-390x170", None, 0, 60, []),
    ("ch4-corridor-1000", "ellipse", 0, 20, []),
]

def digest(res):
    h = {}
    for k, v in sorted(res.frames.items()):
        h[k] = hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()[:16]
    h["timeseries"] = hashlib.sha256(res.timeseries.to_csv(index=False).encode()).hexdigest()[:16]
    h["events"] = hashlib.sha256(json.dumps(res.events, sort_keys=True, default=str).encode()).hexdigest()[:16]
    h["path"] = hashlib.sha256(np.asarray(res.path_lengths).tobytes()).hexdigest()[:16]
    return h

def case_strategy(sc, name, params: dict):
    """The case's strategy: its name, or an instance with ``params`` where the strategy accepts them."""
    from swarmshape.control import strategies
    from swarmshape.registry import check_keyword_params

    kind = name or sc.controller.kind
    if not params or check_keyword_params(strategies.get(kind), params, "params"):
        return name
    base = dict(sc.controller.params) if kind == sc.controller.kind else {}
    return strategies.make(kind, {**base, **params})


def run_all(path: str, params: dict | None = None) -> None:
    out = {}
    for name, strat, seed, tmax, extra in CASES:
        if name.startswith("experiments/"):
            spec = yaml.safe_load((HERE.parent / name).read_text(encoding="utf-8"))
            sc_name = spec["scenarios"][0]
            ov = [f"{k}={json.dumps(v)}" for k, v in (spec.get("set") or {}).items()]
        else:
            sc_name, ov = name, []
        sc = load_scenario(sc_name, ov + extra + [f"run.max_time={tmax}"])
        res = Simulation(sc, case_strategy(sc, strat, params or {}), seed=seed).run()
        s = {k: v for k, v in res.summary.items() if k not in TIMING}
        key = f"{name}|{strat}|{seed}|{tmax}|{extra}"
        out[key] = {"summary": s, "hash": digest(res)}
        print(key, s["success"], s["steps"], flush=True)
    Path(path).write_text(json.dumps(out, indent=1, sort_keys=True, default=str), encoding="utf-8")


def compare(a_path: str, b_path: str) -> int:
    a = json.loads(Path(a_path).read_text(encoding="utf-8"))
    b = json.loads(Path(b_path).read_text(encoding="utf-8"))
    bad = 0
    for k in a:
        if k not in b:
            print("MISSING", k)
            bad += 1
            continue
        sa, sb = a[k]["summary"], b[k]["summary"]
        ds = [x for x in set(sa) | set(sb) if sa.get(x) != sb.get(x)]
        dh = [x for x in a[k]["hash"] if a[k]["hash"][x] != b[k]["hash"].get(x)]
        print("SAME" if not ds and not dh else "DIFF", k, ds[:6], dh[:6])
        bad += bool(ds or dh)
    print(f"different: {bad} of {len(a)}")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "digest":
        run_all(sys.argv[2], {k: yaml.safe_load(v) for k, v in (a.split("=", 1) for a in sys.argv[3:])})
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
