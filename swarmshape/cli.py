"""The ``swarmshape`` command line.

Exit codes: 0 success, 1 a run or sweep failed at run time, 2 bad input (one
``field.path: reason`` line per problem on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from pathlib import Path

from .errors import ScenarioError, SwarmshapeError
from .limits import MAX_AGENTS, MAX_INT, short_repr

DEMO_SCENARIO = "ch3-open-40"
DEMO_STRATEGY = "apf"

SUMMARY_KEYS = [
    "scenario", "strategy", "agents", "seed", "success", "reached_fraction", "targets_reached", "mission_time",
    "steps", "wall_time", "obstacle_collisions", "agent_collisions", "min_agent_distance",
    "structural_density_mean", "structural_density_kind", "cohesion_index_mean", "tvi",
    "path_length_mean", "failed_agents", "splits", "merges",
]


class _Progress:
    """A one-line progress bar on stderr for runs longer than a couple of seconds."""

    def __init__(self, enabled: bool, delay: float = 2.0):
        self.enabled = enabled
        self.start = time.perf_counter()
        self.delay = delay
        self.shown = False
        self.tty = sys.stderr.isatty()
        self.last_line = 0.0

    def __call__(self, step: int, total: int, t: float, reached: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.start < self.delay:
            return
        frac = step / max(1, total)
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        text = f"[{bar}] {100 * frac:5.1f}%  t={t:7.1f}s  reached {100 * reached:5.1f}%  {now - self.start:6.1f}s"
        if self.tty:
            sys.stderr.write("\r" + text)
            sys.stderr.flush()
            self.shown = True
        elif now - self.last_line > 10:
            sys.stderr.write(text + "\n")
            self.last_line = now

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else str(v)
    return "-" if v is None else str(v)


def print_summary(summary: dict, out: Path | None) -> None:
    width = max(len(k) for k in SUMMARY_KEYS)
    for k in SUMMARY_KEYS:
        if k in summary:
            print(f"  {k:<{width}}  {_fmt(summary[k])}")
    if out is not None:
        print(f"  {'output':<{width}}  {out}")


def _build_scenario(args):
    from .scenarios import load_scenario
    from .start import sets_goal_tolerance, with_agent_count

    overrides = list(args.set or [])
    if getattr(args, "max_time", None) is not None:
        overrides.append(f"run.max_time={args.max_time}")
    scenario = load_scenario(args.scenario, overrides)
    if getattr(args, "agents", None) is not None:
        scenario = with_agent_count(scenario, args.agents, scale_goal=not sets_goal_tolerance(overrides))
    return scenario


def _check_ranges(args) -> None:
    """One line per out-of-range numeric option, before anything is loaded."""
    problems = []
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed <= MAX_INT:
        problems.append(f"--seed: must be an integer in 0..2**63-1, got {seed}")
    agents = getattr(args, "agents", None)
    if agents is not None and not 1 <= agents <= MAX_AGENTS:
        problems.append(f"--agents: must be an integer in 1..{MAX_AGENTS}, got {agents}")
    max_time = getattr(args, "max_time", None)
    if max_time is not None and not (math.isfinite(max_time) and max_time > 0):
        problems.append(f"--max-time: must be a finite number > 0, got {max_time}")
    if problems:
        raise ScenarioError(problems)
    _apply_threads(args)


def _apply_threads(args) -> None:
    """``--threads N``: the parallel kernels' thread count for this process (checked, one line if bad)."""
    threads = getattr(args, "threads", None)
    if threads is None:
        return
    if not 1 <= threads <= MAX_THREADS:
        raise ScenarioError(f"--threads: must be an integer in 1..{MAX_THREADS}, got {threads}")
    from .accel import set_threads

    set_threads(threads)


#: Most threads ``--threads`` accepts (numba caps it at the cores it found).
MAX_THREADS = 1024


def default_run_dir(scenario_name: str, strategy_name: str, seed: int) -> Path:
    """``runs/<scenario>-<strategy>-<seed>``, each part made a safe file name."""
    from .rundir import safe_name

    return Path("runs") / f"{safe_name(scenario_name)}-{safe_name(strategy_name, 'strategy')}-{seed}"


def cmd_run(args) -> int:
    from .rundir import RunDirWriter
    from .sim import Simulation, make_strategy

    _check_ranges(args)
    scenario = _build_scenario(args)
    strategy = make_strategy(scenario, args.strategy)  # validates params before anything runs
    seed = scenario.seed if args.seed is None else args.seed
    out = Path(args.out) if args.out else default_run_dir(scenario.name, strategy.name, seed)
    writer = RunDirWriter(out, where="--out")
    writer.open()  # refuses a bad --out before the run, not after it
    try:
        progress = _Progress(enabled=not args.quiet)
        sim = Simulation(scenario, strategy, seed=seed, progress=progress)
        try:
            result = sim.run()
        finally:
            progress.close()
        result.save(out, plot=not args.no_plot, animate=getattr(args, "animate", False), writer=writer)
    except BaseException:
        writer.abort()
        raise
    if not args.quiet:
        print(f"swarmshape run: {scenario.name} with {strategy.name}")
    print_summary(result.summary, out)
    if getattr(args, "view", False):
        from .exports import write_view

        write_view(out, open_browser=not args.no_open)
    return 0


def cmd_demo(args) -> int:
    args.scenario = DEMO_SCENARIO
    args.strategy = args.strategy or DEMO_STRATEGY
    args.agents = None
    args.max_time = None
    args.set = []
    return cmd_run(args)


def _validate_each(files, check) -> int:
    """Print ``FILE: ok (...)`` or one ``FILE: problem`` line per problem for each file; 2 if any failed."""
    status = 0
    for name in files:
        try:
            print(f"{name}: ok ({check(name)})")
        except ScenarioError as err:
            for p in err.problems:
                print(f"{name}: {p}", file=sys.stderr)
            status = 2
    return status


def cmd_validate(args) -> int:
    from .scenarios import load_scenario
    from .sim import make_strategy

    def check(name: str) -> str:
        sc = load_scenario(name, list(args.set or []))
        make_strategy(sc)
        return f"{sc.name}: {sc.swarm.count} agents, {len(sc.obstacles)} obstacles, strategy {sc.controller.kind}"

    return _validate_each(args.files, check)


def cmd_fleet_validate(args) -> int:
    """``swarmshape fleet validate FILE...``: each fleet file and its keys checked; one line per problem."""
    from .fleet.config import load_fleet

    def check(name: str) -> str:
        fleet, keys = load_fleet(name)
        return (f"fleet {fleet.fleet}: {len(fleet.robots)} robots, {len(keys)} keys, "
                f"{fleet.network.mode} mode, cycle {fleet.cycle:g} s")

    return _validate_each(args.files, check)


def cmd_scenarios(args) -> int:
    from .scenarios import list_scenarios

    items = list_scenarios()
    width = max(len(n) for n, _ in items)
    for name, desc in items:
        print(f"{name:<{width}}  {desc}")
    return 0


def _print_registry(registry) -> int:
    names = registry.names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {registry.doc(name)}")
    return 0


def cmd_tuners(args) -> int:
    from .tuning import tuners

    return _print_registry(tuners)


def cmd_strategies(args) -> int:
    from .control import strategies

    return _print_registry(strategies)


def _family_params(items: list[str]) -> dict:
    """``--set param=value`` items of ``generate`` as a mapping (values parsed as YAML)."""
    from .config import parse_override_value

    params, problems = {}, []
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            problems.append(f"--set {item}: expected PARAM=VALUE")
            continue
        params[key] = parse_override_value(raw)
    if problems:
        raise ScenarioError(problems)
    return params


def write_text_atomically(path: Path, text: str, where: str, force: bool = False) -> None:
    """Write ``text`` to ``path`` through a temporary file; an existing file is kept unless ``force``."""
    if path.is_dir():
        raise ScenarioError(f"{where}: {path} is a directory")
    if path.exists() and not force:
        raise ScenarioError(f"{where}: {path} exists; pass --force to replace it")
    if not path.parent.is_dir():
        raise ScenarioError(f"{where}: no such directory {path.parent}")
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _tour_text(check) -> str:
    """``", every target in 123.4 m"`` where the mission's walk is a tour through the targets, else empty."""
    if check.mission_length > check.route_length + 1e-9:
        return f", every target in {check.mission_length:.1f} m"
    return ""


def cmd_generate(args) -> int:
    from .maps import generate

    _check_ranges(args)
    g = generate(args.family, args.seed, _family_params(args.set or []), agents=args.agents,
                 strategy=args.strategy or "ellipse")
    text = g.to_yaml()
    if args.out is None:
        sys.stdout.write(text)
        return 0
    write_text_atomically(Path(args.out), text, "--out", force=args.force)
    sc = g.scenario
    print(f"{args.out}: {args.family} seed {args.seed} (draw {g.attempt}), {sc.swarm.count} agents, "
          f"{sc.arena.width:.4g} x {sc.arena.height:.4g} m, {len(sc.obstacles)} obstacles, "
          f"route {g.check.route_length:.1f} m at {g.check.clearance:.3g} m clearance{_tour_text(g.check)}, "
          f"max_time {sc.run.max_time:g} s")
    return 0


def cmd_families(args) -> int:
    from .maps import families

    for name in families.names():
        print(f"{name:<10} {families.doc(name)}")
    return 0


def cmd_sweep(args) -> int:
    from .experiments import load_sweep_spec, run_sweep

    spec = load_sweep_spec(args.spec)
    if args.workers is not None:
        if args.workers < 1:
            raise ScenarioError(f"--workers: must be >= 1, got {args.workers}")
        from dataclasses import replace

        spec = replace(spec, workers=args.workers)
    if args.out:
        from dataclasses import replace

        from .experiments import check_table_path

        spec = replace(spec, out=check_table_path(Path(args.out), "--out"))
    if args.param:
        spec = _with_params(spec, args)
    if args.batch is not None:
        from dataclasses import replace

        from .experiments import MAX_BATCH

        if not 1 <= args.batch <= MAX_BATCH:
            raise ScenarioError(f"--batch: must be in 1..{MAX_BATCH}, got {args.batch}")
        spec = replace(spec, batch=args.batch)

    started = time.monotonic()
    failed_so_far = []

    def on_row(row, k, total):
        if row["status"] != "ok":
            failed_so_far.append(k)
        if not args.quiet:
            state = "ok" if row["status"] == "ok" else f"ERROR {row['error']}"
            if row.get("batch_refused"):
                state += f" (alone: {row['batch_refused']})"
            bar = progress_bar(k, total, time.monotonic() - started, len(failed_so_far))
            print(f"{bar} {row['scenario']} {row['strategy']} N={row['agents']} seed={row['seed']}: {state}",
                  flush=True)

    if args.address is not None and args.backend != "ray":
        raise ScenarioError("--address: only with --backend ray")
    df = run_sweep(spec, retry_failed=args.retry_failed, on_row=on_row, backend=args.backend, address=args.address)
    failed = int((df["status"] != "ok").sum()) if len(df) else 0
    print(f"{len(df)} cells in {spec.out} ({failed} failed)")
    return 0


#: Width of the sweep's progress bar [characters].
BAR_WIDTH = 20


def progress_bar(done: int, total: int, elapsed: float, failed: int = 0) -> str:
    """``[######--------------] 3/10 cells, 1 failed, 12 s, ETA 28 s``: a sweep's progress after ``done`` cells."""
    filled = round(BAR_WIDTH * done / total) if total else BAR_WIDTH
    eta = elapsed / done * (total - done) if done else float("nan")
    tail = f", ETA {eta:.0f} s" if done < total and eta == eta else ""
    fails = f", {failed} failed" if failed else ""
    return f"[{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {done}/{total} cells{fails}, {elapsed:.0f} s{tail}"


def _with_params(spec, args):
    """The spec with ``--param NAME=VALUE`` strategy parameters over its ``params`` (its table untouched)."""
    from dataclasses import replace

    from .config import parse_override_value
    from .experiments import check_strategy_params

    if not args.out:
        raise ScenarioError("--param: needs --out (the spec's own table holds cells run with the spec's params)")
    extra = {}
    for item in args.param:
        name, sep, raw = item.partition("=")
        if not sep or not name.strip():
            raise ScenarioError(f"--param {short_repr(item)}: expected NAME=VALUE")
        extra[name.strip()] = parse_override_value(raw)
    params = {**(spec.params or {}), **extra}
    problems: list[str] = []
    check_strategy_params(params, spec.strategies, problems, where="--param")
    if problems:
        raise ScenarioError(problems)
    return replace(spec, params=params)


#: The help of ``--threads``.
THREADS_HELP = "threads of the parallel kernels (numba; default: every core numba finds)"
#: ``swarmshape bench``'s strategies when none are named.
BENCH_STRATEGIES = ("apf", "ellipse", "polygon", "split_merge")
#: Most timed steps per bench case.
MAX_BENCH_STEPS = 10_000
#: Most worlds of a batched bench case.
MAX_BENCH_WORLDS = 10_000


def cmd_bench(args) -> int:
    """``swarmshape bench``: print one table row per case as it finishes (:mod:`swarmshape.bench`)."""
    from .bench import bench_batch_case, bench_case, bench_table
    from .control import strategies as registry

    names = list(args.strategies or BENCH_STRATEGIES)
    unknown = [s for s in names if s not in registry]
    if unknown:
        raise ScenarioError(f"--strategies: unknown {unknown}; registered: {', '.join(registry.names())}")
    bad = [n for n in args.agents if not 1 <= n <= MAX_AGENTS]
    if bad:
        raise ScenarioError(f"--agents: each must be in 1..{MAX_AGENTS:,}, got {bad}")
    if not 1 <= args.steps <= MAX_BENCH_STEPS:
        raise ScenarioError(f"--steps: must be in 1..{MAX_BENCH_STEPS}, got {args.steps}")
    if not 1 <= args.worlds <= MAX_BENCH_WORLDS:
        raise ScenarioError(f"--worlds: must be in 1..{MAX_BENCH_WORLDS}, got {args.worlds}")
    if args.worlds > 1:
        refused = [s for s in names if registry.make(s, {"route": False}).batch_problems()]
        if refused:
            raise ScenarioError(f"--worlds: {', '.join(refused)} cannot run as a batch of worlds (apf can)")
    _apply_threads(args)
    header = bench_table([]).splitlines()
    print("\n".join(header), flush=True)
    for name in names:
        for n in args.agents:
            for start in args.start:
                row = (bench_case(name, n, start, args.steps, seed=args.seed) if args.worlds == 1 else
                       bench_batch_case(name, n, start, args.steps, args.worlds, seed=args.seed))
                print(bench_table([row]).splitlines()[-1], flush=True)
    return 0


def cmd_view(args) -> int:
    """``swarmshape view RUN_DIR`` (:func:`swarmshape.exports.cmd_view`)."""
    from .exports import cmd_view as run_view

    return run_view(args)


def cmd_export(args) -> int:
    """``swarmshape export RUN_DIR --mp4 --mcap`` (:mod:`swarmshape.exports`)."""
    from .exports import cmd_export as run_export

    return run_export(args)


def cmd_stats(args) -> int:
    import pandas as pd

    from .experiments import read_table, stats_table

    df = read_table(Path(args.table))
    by = args.by.split(",") if args.by else None
    metrics = args.metric.split(",") if args.metric else None
    table = stats_table(df, by, metrics)
    if args.csv:
        table.to_csv(sys.stdout, index=False)
    else:
        with pd.option_context("display.max_rows", None, "display.max_columns", None, "display.width", 200):
            print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line (``swarmshape run: --seed: ...``), exit 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="swarmshape", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def run_opts(sp, scenario=True):
        if scenario:
            sp.add_argument("scenario", help="built-in scenario name or YAML file")
        sp.add_argument("--strategy", help="strategy name (default: the scenario's controller.kind)")
        sp.add_argument("--seed", type=int, help="run seed (default: the scenario's seed)")
        sp.add_argument("--out", help="run directory (default runs/<scenario>-<strategy>-<seed>)")
        sp.add_argument("--quiet", action="store_true", help="no progress bar")
        sp.add_argument("--no-plot", action="store_true", help="skip the figures")
        sp.add_argument("--animate", action="store_true", help="also write animation.gif")
        sp.add_argument("--threads", type=int, help=THREADS_HELP)

    r = sub.add_parser("run", help="run a scenario and write a run directory")
    r.add_argument("--view", action="store_true", help="also write the replay page (replay.html) and open it")
    r.add_argument("--no-open", action="store_true", help="with --view: write the page, do not open it")
    run_opts(r)
    r.add_argument("--agents", type=int, help="number of agents (start region rescaled)")
    r.add_argument("--max-time", type=float, help="override run.max_time [s]")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario field by dotted path")
    r.set_defaults(func=cmd_run)

    d = sub.add_parser("demo", help=f"run the built-in demo ({DEMO_SCENARIO} with {DEMO_STRATEGY})")
    run_opts(d, scenario=False)
    d.set_defaults(func=cmd_demo)

    v = sub.add_parser("validate", help="check scenario files; one line per problem, exit 2 if any")
    v.add_argument("files", nargs="+")
    v.add_argument("--set", action="append", metavar="KEY=VALUE")
    v.set_defaults(func=cmd_validate)

    fl = sub.add_parser("fleet", help="the robot fleet (Chapter 7): fleet files, world, central controller")
    fl_sub = fl.add_subparsers(dest="fleet_command", required=True)
    fv = fl_sub.add_parser("validate", help="check fleet files and their keys; one line per problem, exit 2 if any")
    fv.add_argument("files", nargs="+")
    fv.set_defaults(func=cmd_fleet_validate)
    _fleet_parsers(sub, fl_sub)

    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(func=cmd_scenarios)
    sub.add_parser("strategies", help="list the registered strategies").set_defaults(func=cmd_strategies)
    sub.add_parser("tuners", help="list the registered gain tuners (apf's tuner param)").set_defaults(func=cmd_tuners)

    g = sub.add_parser("generate", help="write a generated map of a registered family as a scenario file")
    g.add_argument("family", help="map family (swarmshape families lists them)")
    g.add_argument("--seed", type=int, default=0, help="map seed (same seed, same map)")
    g.add_argument("--agents", type=int, default=20, help="swarm size the map is built and checked for")
    g.add_argument("--strategy", help="the scenario's controller.kind (default ellipse)")
    g.add_argument("--set", action="append", metavar="PARAM=VALUE",
                   help="a family parameter: a number or a [lo, hi] range")
    g.add_argument("--out", help="scenario file to write (default: print the YAML)")
    g.add_argument("--force", action="store_true", help="replace an existing --out file")
    g.set_defaults(func=cmd_generate)
    sub.add_parser("families", help="list the registered map families").set_defaults(func=cmd_families)

    s = sub.add_parser("sweep", help="run scenario x strategy x N x seed cells into a Parquet table")
    s.add_argument("spec")
    s.add_argument("--workers", type=int)
    s.add_argument("--out")
    s.add_argument("--retry-failed", action="store_true", help="run failed cells again")
    s.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a strategy parameter for every cell, over the spec's params (needs --out)")
    s.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local processes (default) or a Ray cluster (the distributed extra)")
    s.add_argument("--address", help="with --backend ray: the cluster (auto, or HOST:PORT); default a local Ray")
    s.add_argument("--batch", type=int, metavar="K",
                   help="step up to K cells of one strategy and swarm size as one batch of worlds (apf)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_sweep)

    bn = sub.add_parser("bench", help="the whole loop's cost per step on this machine, phase by phase")
    bn.add_argument("--strategies", nargs="+", help="registered strategies (default: apf ellipse polygon split_merge)")
    bn.add_argument("--agents", nargs="+", type=int, default=[100, 1000], help="swarm sizes (default 100 1000)")
    bn.add_argument("--start", nargs="+", choices=("dense", "sparse"), default=["dense", "sparse"],
                    help="packed disc at r^s, or random free points in a wider disc")
    bn.add_argument("--steps", type=int, default=40, help="timed steps per case (default 40)")
    bn.add_argument("--seed", type=int, default=0)
    bn.add_argument("--worlds", type=int, default=1,
                    help="B bench worlds of each size stepped as one batch (apf, route: false; default 1)")
    bn.add_argument("--threads", type=int, help=THREADS_HELP)
    bn.set_defaults(func=cmd_bench)

    vw = sub.add_parser("view", help="write a self-contained replay page (replay.html) of a run and open it")
    vw.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (swarmshape run --out ...)")
    vw.add_argument("--no-open", action="store_true", help="write the page only")
    vw.set_defaults(func=cmd_view)

    ex = sub.add_parser("export", help="a run directory's replay as MP4 video and/or MCAP (Foxglove schemas)")
    ex.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (swarmshape run --out ...)")
    ex.add_argument("--mp4", action="store_true", help="write replay.mp4 (imageio-ffmpeg)")
    ex.add_argument("--mcap", action="store_true", help="write replay.mcap (scene, poses, scans, events)")
    ex.add_argument("--fps", type=int, default=20, help="frames per second of the MP4 (default 20)")
    ex.set_defaults(func=cmd_export)

    st = sub.add_parser("stats", help="mean, std, COV, Q1, Q3, IQR, median, max, min per group")
    st.add_argument("table")
    st.add_argument("--by", help="comma-separated group columns (default scenario,strategy,agents)")
    st.add_argument("--metric", help="comma-separated metric columns")
    st.add_argument("--csv", action="store_true")
    st.set_defaults(func=cmd_stats)
    return p


def _fleet_parsers(sub, fl_sub) -> None:
    """``fleet world``, ``fleet run``, ``fleet up`` and ``robot`` (their code is imported when one runs)."""

    def fc_cmd(name: str):
        def run(args):
            from .fleet import commands

            return getattr(commands, name)(args)

        return run

    def clock_opts(sp, child: bool):
        sp.add_argument("--time-scale", type=float, default=1.0,
                        help="fleet seconds per wall second (simulated fleets only; 1 on robots)")
        if child:
            sp.add_argument("--parent", type=int, help=argparse.SUPPRESS)
            sp.add_argument("--duration", type=float, help="stop after this many fleet seconds")

    def camera_opt(sp):
        sp.add_argument("--camera", choices=("noise", "synthetic"), default="noise",
                        help="the simulated overhead camera: the truth plus the fleet file's noise (default), or "
                             "frames rendered from the truth and read by the ArUco/LK localiser (OpenCV)")

    def mission_opts(sp):
        sp.add_argument("scenario", help="built-in scenario name or YAML file")
        sp.add_argument("--strategy", help="strategy name (default: the scenario's controller.kind)")
        sp.add_argument("--seed", type=int, help="mission seed (default: the scenario's seed)")
        sp.add_argument("--out", help="run directory (default runs/<scenario>-<strategy>-<seed>-fleet)")
        sp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario field")
        sp.add_argument("--no-plot", action="store_true", help="skip the figures")
        sp.add_argument("--quiet", action="store_true")
        sp.add_argument("--start-timeout", type=float, help="seconds to wait for every robot (default 20, or 3 per robot when more)")

    w = fl_sub.add_parser("world", help="a simulated fleet's world process: true state, echoes, camera")
    w.add_argument("scenario")
    w.add_argument("--fleet", required=True, help="fleet file")
    w.add_argument("--seed", type=int, default=0, help="mission seed (start placement, slip, camera noise)")
    w.add_argument("--set", action="append", metavar="KEY=VALUE")
    camera_opt(w)
    clock_opts(w, child=True)
    w.set_defaults(func=fc_cmd("cmd_fleet_world"))

    r = fl_sub.add_parser("run", help="the central controller: run a mission over a fleet, write a run directory")
    mission_opts(r)
    r.add_argument("--fleet", required=True, help="fleet file")
    clock_opts(r, child=False)
    r.set_defaults(func=fc_cmd("cmd_fleet_run"))

    u = fl_sub.add_parser("up", help="start world, robots and central controller on this machine; run the mission")
    mission_opts(u)
    u.add_argument("--simulated", action="store_true", help="simulated robots (required)")
    u.add_argument("--robots", type=int, help="number of robots (default: the scenario's agents, or --fleet's)")
    u.add_argument("--fleet", help="fleet file (default: generated, with fresh keys)")
    u.add_argument("--loss", type=float, help="message loss probability on every fleet link")
    u.add_argument("--latency", type=float, help="latency added to every fleet message [s]")
    u.add_argument("--jitter", type=float, help="latency jitter [s]")
    u.add_argument("--kill", action="append", metavar="ROBOT@SECONDS", help="kill a robot's process at that time")
    camera_opt(u)
    clock_opts(u, child=False)
    u.set_defaults(func=fc_cmd("cmd_fleet_up"))

    ck = fl_sub.add_parser("check", help="pre-flight: every robot answers, its sonars read sane values, its "
                                          "motors turn its wheels (exit 1 when one is not ready)")
    ck.add_argument("--fleet", help="fleet file (its central key); required unless --simulated")
    ck.add_argument("--simulated", metavar="SCENARIO",
                    help="start a simulated fleet of this scenario's robots here and check it")
    ck.add_argument("--listen", type=float, default=1.5, help="seconds to collect messages before the spin")
    ck.add_argument("--start-timeout", type=float, default=5.0,
                    help="seconds to wait for every robot's first readings (default 5)")
    ck.add_argument("--spin-speed", type=float, default=3.0, help="wheel speed of each spin in place [rad/s]")
    ck.add_argument("--spin-time", type=float, default=1.0, help="duration of each spin [s]")
    ck.add_argument("--no-motors", action="store_true", help="answers and sensors only (no room to turn)")
    ck.add_argument("--no-camera", action="store_true", help="do not require the camera to see the robots")
    ck.set_defaults(func=fc_cmd("cmd_fleet_check"))

    rb = sub.add_parser("robot", help="a robot node (Chapter 7's SonPI): commands in, sensing out")
    rb.add_argument("--id", type=int, required=True, help="this robot's id in the fleet file")
    rb.add_argument("--fleet", required=True, help="fleet file")
    body = rb.add_mutually_exclusive_group(required=True)
    body.add_argument("--simulated", action="store_true", help="a body simulated by the fleet's world process")
    body.add_argument("--hardware", action="store_true",
                      help="this Raspberry Pi's sonars, motors and encoders (the fleet file's hardware entry)")
    rb.add_argument("--seed", type=int, default=0, help="seed of the sonars' noise")
    clock_opts(rb, child=True)
    rb.set_defaults(func=fc_cmd("cmd_robot"))

    cam = sub.add_parser("camera", help="the overhead camera (Chapter 7): robot poses from ArUco markers, to the fleet")
    cam.add_argument("--fleet", required=True, help="fleet file (its camera entry: key, rate, arena, markers)")
    cam.add_argument("--source", help="camera device (0, /dev/video0), video file or folder of images")
    cam.add_argument("--markers", metavar="DIR",
                     help="write printable PNGs of every robot's marker and the corner markers into DIR (new)")
    cam.add_argument("--echo", action="store_true", help="print every frame's poses [cm, cm, deg] (calibration)")
    cam.add_argument("--duration", type=float, help="stop after this many seconds (default: the end of the source)")
    cam.set_defaults(func=fc_cmd("cmd_camera"))


#: seconds a stopped command waits for its sweep workers to end
_WORKER_GRACE = 2.0


def _stop_workers() -> None:
    """Terminate this process's worker processes (a sweep's pool), so none runs on as an orphan.

    ``os._exit`` skips the pool's shutdown; a worker of a sweep stopped by
    SIGTERM (sent to the parent alone, as job schedulers and ``kill`` do)
    would otherwise finish its cell and wait for work that never comes.
    """
    import multiprocessing

    children = multiprocessing.active_children()
    for child in children:
        child.terminate()
    deadline = time.monotonic() + _WORKER_GRACE
    for child in children:
        child.join(max(0.0, deadline - time.monotonic()))


def _on_stop_signal(signum, frame):
    """Ctrl-C or SIGTERM: remove staged output, say so in one line, exit at once.

    An exception raised from a handler can be swallowed (a signal that lands
    inside a ctypes callback, as numba's compiler uses, is only printed), so
    the handler cleans up and leaves itself instead of raising.
    """
    from .rundir import abort_open_writers

    abort_open_writers()
    _stop_workers()
    if "swarmshape.fleet.launch" in sys.modules:
        sys.modules["swarmshape.fleet.launch"].stop_launched()
    interrupted = signum == signal.SIGINT
    sys.stderr.write(("interrupted" if interrupted else "terminated") + "; no partial output left\n")
    sys.stderr.flush()
    os._exit(_EXIT_SIGINT if interrupted else _EXIT_SIGTERM)


#: exit status of a command stopped by Ctrl-C: like any other refusal (one line, nothing half-written)
_EXIT_SIGINT = 2
#: exit status of a command stopped by SIGTERM: 128 + the signal, as job schedulers expect
_EXIT_SIGTERM = 128 + signal.SIGTERM


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        return


def main(argv: list[str] | None = None) -> int:
    """Run one command; every failure is one line on stderr and an exit status.

    0 success; 2 bad input (one ``field.path: reason`` line per problem) or a
    closed output pipe; 1 a run that failed at run time or ran out of memory;
    2 / 143 when stopped by Ctrl-C / SIGTERM (staged output removed).
    A sweep's table is only ever replaced whole, so a stopped sweep keeps
    every finished cell.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # usage errors (one line, 2) and --help (0)
        return int(stop.code or 0)
    previous = {}
    if argv is None and threading_is_main():  # the command line; callers in-process keep their handlers
        previous = {s: signal.signal(s, _on_stop_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()
        return status
    except ScenarioError as err:
        for line in err.problems:
            print(line, file=sys.stderr)
        return 2
    except SwarmshapeError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        _quiet_stdout()
        print("swarmshape: output closed before the command finished (broken pipe)", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: out of memory; make the scenario or sweep smaller", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; no partial output left", file=sys.stderr)
        return _EXIT_SIGINT
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def threading_is_main() -> bool:
    """Signal handlers can only be installed from the main thread."""
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
