"""The fleet's commands: ``fleet world``, ``robot --simulated``, ``fleet run`` and ``fleet up``.

Each is a function of parsed arguments returning an exit status; the
command line (:mod:`swarmshape.cli`) wires them to its parser and turns
:class:`~swarmshape.errors.ScenarioError` into one line per problem, exit 2.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..limits import read_yaml_file
from ..record import RunResult
from ..runtime import Mission, MissionContext
from .clock import MAX_TIME_SCALE, FleetClock, Pacer, parent_alive
from .config import FleetFile, load_fleet, parse_fleet
from .launch import Launcher, open_link, scenario_body, simulated_fleet, write_fleet_file
from .plant import START_PER_ROBOT, START_TIMEOUT, FleetMonitor, FleetPlant

__all__ = ["fleet_scenario", "run_central", "cmd_fleet_world", "cmd_robot", "cmd_fleet_run", "cmd_fleet_up",
           "cmd_fleet_check", "cmd_camera", "parse_kill"]

#: Most robots ``fleet up`` starts on one machine (each is a process).
MAX_LOCAL_ROBOTS = 64


def fleet_scenario(scenario, fleet: FleetFile):
    """The scenario with one agent per robot of the fleet (start region rescaled as ``--agents`` does)."""
    from ..start import with_agent_count

    n = len(fleet.robots)
    return scenario if scenario.swarm.count == n else with_agent_count(scenario, n)


#: Longest wait for the robots a command accepts [s].
MAX_START_TIMEOUT = 3600.0


def _check_scale(value: float, start_timeout: float | None = None) -> None:
    """``--time-scale`` and ``--start-timeout`` in range, or one line naming the option."""
    if not (0 < value <= MAX_TIME_SCALE):
        raise ScenarioError(f"--time-scale: must be in (0, {MAX_TIME_SCALE:g}], got {value}")
    if start_timeout is not None and not (0 < start_timeout <= MAX_START_TIMEOUT):
        raise ScenarioError(f"--start-timeout: must be in (0, {MAX_START_TIMEOUT:g}] seconds, got {start_timeout}")


def _load(args):
    from ..scenarios import load_scenario

    _check_scale(args.time_scale, getattr(args, "start_timeout", None))
    fleet, keys = load_fleet(args.fleet)
    scenario = fleet_scenario(load_scenario(args.scenario, list(args.set or [])), fleet)
    return scenario, fleet, keys


# ----------------------------------------------------------------------------- world and robots


def cmd_fleet_world(args) -> int:
    """``swarmshape fleet world SCENARIO --fleet F``: the simulated fleet's true state, until stopped."""
    from .world import FleetWorld

    scenario, fleet, keys = _load(args)
    if args.camera == "synthetic":
        _need_opencv()
    clock = FleetClock(args.time_scale)
    link = open_link(fleet, keys, "world", clock=clock)
    try:
        world = FleetWorld(scenario, fleet, keys, link=link, clock=clock, seed=args.seed, camera=args.camera)
        world.run(lambda: parent_alive(args.parent) and (args.duration is None or clock.now() < args.duration))
    finally:
        link.close()
    return 0


def _need_opencv() -> None:
    """``--camera synthetic`` renders and reads frames with OpenCV: one line when it is not installed."""
    import importlib.util

    if importlib.util.find_spec("cv2") is None:
        raise ScenarioError('--camera: synthetic needs OpenCV (pip install "swarmshape[robots]")')


def cmd_robot(args) -> int:
    """``swarmshape robot --id K --fleet F --simulated|--hardware``: one SonPI's node, until stopped."""
    from .robot import RobotNode, SimulatedBody

    _check_scale(args.time_scale)
    fleet, keys = load_fleet(args.fleet)
    try:
        entry = fleet.robot(args.id)
    except KeyError:
        raise ScenarioError(f"--id: robot {args.id} is not in {args.fleet}") from None
    if args.hardware:
        body = _hardware_body(entry, args)
    elif fleet.world is None:
        raise ScenarioError(f"world: {args.fleet} has no world entry; a simulated robot needs one")
    else:
        body = SimulatedBody(args.id, world=fleet.world.id)
    clock = FleetClock(args.time_scale)
    try:
        link = open_link(fleet, keys, "robot", robot=args.id, clock=clock, seed=[args.seed, args.id])
        try:
            node = RobotNode(entry, fleet, body=body, link=link, clock=clock,
                             rng=np.random.default_rng([args.seed, args.id, 1]))
            node.run(lambda: parent_alive(args.parent) and (args.duration is None or clock.now() < args.duration))
        finally:
            link.close()
    finally:
        if args.hardware:
            body.close()
    return 0


def _hardware_body(entry, args):
    """The robot's real body from its fleet-file ``hardware`` entry (one-line errors off a Raspberry Pi)."""
    import warnings

    from .hardware import open_hardware

    if entry.hardware is None:
        raise ScenarioError(f"robots[id={entry.id}].hardware: {args.fleet} gives no wiring for robot {entry.id}")
    if args.time_scale != 1.0:
        raise ScenarioError("--time-scale: a robot with hardware runs in real time (1)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gpiozero warns for every pin factory it tries before failing
        return open_hardware(entry.hardware, entry.body)


# ----------------------------------------------------------------------------- the overhead camera


def cmd_camera(args) -> int:
    """``swarmshape camera --fleet F --source S``: robot poses from an overhead camera, published to the fleet.

    Frames come from ``--source`` (a camera device, a video file or a folder
    of images) at most at the fleet file's ``camera.rate``; every frame's
    poses (metres, radians; only the robots located in it) go to the fleet
    as one :class:`~swarmshape.fleet.messages.CameraPoses` signed with the
    camera's key. Ends with the source, or after ``--duration`` seconds.
    """
    from .camera import ArenaMarkers, Localiser, frames_from
    from .messages import CameraPoses

    fleet, keys = load_fleet(args.fleet)
    cam = fleet.camera
    if cam is None:
        raise ScenarioError(f"camera: {args.fleet} has no camera entry (id and key)")
    if args.markers:
        return _write_markers(fleet, Path(args.markers))
    if not args.source:
        raise ScenarioError("--source: give a camera device, video file or folder of images (or --markers DIR)")
    if cam.arena is None:
        raise ScenarioError(f"camera.arena: {args.fleet} does not give the arena's [width, height] in metres")
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError(f"--duration: must be > 0 seconds, got {args.duration}")
    localiser = Localiser([r.id for r in fleet.robots], ArenaMarkers.inset(*cam.arena, cam.corner_inset),
                          lost_after=cam.lost_after, detect_every=cam.detect_every, marker_side=cam.marker_side)
    frames = frames_from(args.source)
    frame = _next_frame(frames)  # a source that does not open fails before the fleet is joined
    clock = FleetClock(1.0)
    link = open_link(fleet, keys, "camera", clock=clock)
    pacer = Pacer(clock, 1.0 / cam.rate)
    sent = located = 0
    try:
        while frame is not None and (args.duration is None or clock.now() < args.duration):
            pacer.tick()
            poses, lost = localiser.locate(frame)
            now = time.time()
            if args.echo:
                print(_pose_line(sent, poses, lost), flush=True)
            sent += 1
            located += len(poses)
            link.send(CameraPoses(sender=cam.id, seq=sent, t_sent=now, t_frame=now,
                                  poses=tuple((r, *p) for r, p in sorted(poses.items()))))
            pacer.wait()
            frame = _next_frame(frames)
    finally:
        link.close()
    rep = localiser.report()
    print(f"swarmshape camera: {sent} frames, {located} poses sent, {rep['lost']} robot-frames lost")
    return 0


def _pose_line(frame: int, poses: dict, lost: list[int]) -> str:
    """One frame's poses as ``frame K: id x y heading ...`` [cm, cm, deg], then the lost robots."""
    cells = [f"{r} {100 * x:.1f} {100 * y:.1f} {math.degrees(h):.1f}" for r, (x, y, h) in sorted(poses.items())]
    return f"frame {frame}: " + ("; ".join(cells) or "none") + (f"; lost {lost}" if lost else "")


def _write_markers(fleet: FleetFile, out: Path) -> int:
    """``camera --markers DIR``: printable PNGs of every robot's marker and the four corner markers."""
    import cv2

    from .camera import PRINT_DPI, marker_images

    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ScenarioError(f"--markers: {out} exists and is not an empty directory; give a new one")
    images = marker_images([r.id for r in fleet.robots], marker_side=fleet.camera.marker_side)
    out.mkdir(parents=True, exist_ok=True)
    for name, img in images.items():
        cv2.imwrite(str(out / name), img)
    side = 1000 * fleet.camera.marker_side
    print(f"swarmshape camera: {len(images)} markers in {out} at {PRINT_DPI} dpi (robots {side:.0f} mm, "
          f"corners {1.5 * side:.0f} mm): print at 100 % scale")
    return 0


def _next_frame(frames):
    """The source's next frame, None at its end; a source that cannot be read is one ``--source`` line."""
    try:
        return next(frames)[1]
    except StopIteration:
        return None
    except ValueError as err:
        raise ScenarioError(f"--source: {err}") from None


# ----------------------------------------------------------------------------- pre-flight


def cmd_fleet_check(args) -> int:
    """``swarmshape fleet check --fleet F``: every robot answers, reads sane sonars and turns its wheels.

    With ``--simulated SCENARIO`` the fleet's world and robots are started
    here first (as ``fleet up`` does) and stopped after the check. Exit 0
    when every robot is ready, 1 when one is not.
    """
    from .check import PreFlight

    if args.simulated:
        return _check_simulated(args)
    if not args.fleet:
        raise ScenarioError("--fleet: give the fleet file of the robots to check (or --simulated SCENARIO)")
    fleet, keys = load_fleet(args.fleet)
    return _preflight(fleet, keys, args, PreFlight)


def _preflight(fleet: FleetFile, keys, args, preflight_cls, start_timeout: float | None = None) -> int:
    clock = FleetClock(1.0)
    link = open_link(fleet, keys, "central", clock=clock)
    try:
        try:
            check = preflight_cls(fleet, link=link, listen=args.listen, spin_speed=args.spin_speed,
                                  spin_time=args.spin_time, motors=not args.no_motors,
                                  camera=False if args.no_camera else None,
                                  start_timeout=args.start_timeout if start_timeout is None else start_timeout)
        except ValueError as err:
            raise ScenarioError(str(err)) from None
        results = check.run()
    finally:
        link.close()
    for r in results:
        print(r.line())
    ready = sum(r.ready for r in results)
    print(f"fleet check: {ready}/{len(results)} robots ready")
    return 0 if ready == len(results) else 1


def _check_simulated(args) -> int:
    """Start a simulated fleet's world and robots for ``args.simulated`` (a scenario), check it, stop it."""
    from ..scenarios import load_scenario
    from .check import PreFlight

    base = load_scenario(args.simulated, [])
    data = _fleet_data(args, base.swarm.count, base)
    fleet = parse_fleet(data)
    work = Path(tempfile.mkdtemp(prefix="swarmshape-check-"))
    try:
        path = write_fleet_file(data, work / "fleet.yaml")
        n = len(fleet.robots)
        sets = [] if n == base.swarm.count else [f"swarm.count={n}"]
        launcher = Launcher(path, args.simulated, overrides=sets, robots=[r.id for r in fleet.robots], seed=0,
                            time_scale=1.0)
        launcher.start()
        try:
            status = _preflight(fleet, fleet.keys(), args, PreFlight,
                                start_timeout=max(START_TIMEOUT, START_PER_ROBOT * n))
            for line in launcher.failed():
                print(f"fleet check: {line}")
            return status
        finally:
            launcher.stop()
    finally:
        shutil.rmtree(work, ignore_errors=True)


# ----------------------------------------------------------------------------- the central controller


def run_central(scenario, fleet: FleetFile, keys: dict[int, bytes], strategy, *, seed: int, clock: FleetClock,
                on_step: Callable[[Mission], None] | None = None, start_timeout: float | None = None) -> RunResult:
    """One mission of ``strategy`` over the fleet (the central controller); its :class:`~swarmshape.record.RunResult`."""
    link = open_link(fleet, keys, "central", clock=clock, seed=seed)
    try:
        plant = FleetPlant(scenario, fleet, link=link, clock=clock, start_timeout=start_timeout)
        context = MissionContext.from_scenario(scenario, strategy.command_kind, **plant.estimate_errors())
        mission = Mission(strategy, plant, context, max_time=scenario.run.max_time,
                          record_every=scenario.run.record_every, monitors=[FleetMonitor(plant)], scenario=scenario,
                          n_obstacles=plant.world.n_obstacles)
        mission.reset(seed)
        while not mission.done:
            mission.step()
            if on_step is not None:
                on_step(mission)
        return mission.result()
    finally:
        link.close()


def _save(result: RunResult, args, default_name: str) -> Path:
    from ..cli import print_summary
    from ..rundir import RunDirWriter

    out = Path(args.out) if args.out else Path("runs") / default_name
    writer = RunDirWriter(out, where="--out")
    writer.open()
    try:
        result.save(out, plot=not args.no_plot, writer=writer)
    except BaseException:
        writer.abort()
        raise
    print_summary(result.summary, out)
    s = result.summary
    print(f"  link: {s.get('link_messages')} messages, {s.get('link_lost')} lost, {s.get('link_dropped')} dropped, "
          f"latency p50/p99 {_ms(s.get('link_latency_p50_ms'))}/{_ms(s.get('link_latency_p99_ms'))} ms; "
          f"cycle work p50/p99 {_ms(s.get('cycle_work_p50_ms'))}/{_ms(s.get('cycle_work_p99_ms'))} ms, "
          f"{s.get('cycle_overruns')} overruns")
    return out


def _ms(v) -> str:
    return "-" if v is None else f"{v:.1f}"


def _open_out(args) -> None:
    """Refuse a bad ``--out`` before anything starts."""
    from ..rundir import RunDirWriter

    if args.out:
        w = RunDirWriter(Path(args.out), where="--out")
        w.open()
        w.abort()


def cmd_fleet_run(args) -> int:
    """``swarmshape fleet run SCENARIO --fleet F``: the central controller of a mission over a running fleet."""
    from ..sim import make_strategy

    scenario, fleet, keys = _load(args)
    strategy = make_strategy(scenario, args.strategy)
    seed = scenario.seed if args.seed is None else args.seed
    _open_out(args)
    clock = FleetClock(args.time_scale)
    result = run_central(scenario, fleet, keys, strategy, seed=seed, clock=clock, start_timeout=args.start_timeout)
    _save(result, args, f"{scenario.name}-{strategy.name}-{seed}-fleet")
    return 0


# ----------------------------------------------------------------------------- fleet up

_KILL = re.compile(r"^(\d{1,5})@(\d+(\.\d+)?)$")


def parse_kill(specs: list[str] | None, ids: list[int]) -> list[tuple[int, float]]:
    """``ROBOT@T`` specs: kill robot ``ROBOT``'s process at fleet time ``T`` [s]."""
    out = []
    for spec in specs or []:
        m = _KILL.match(spec)
        if m is None:
            raise ScenarioError(f"--kill: expected ROBOT@SECONDS, got {spec!r}")
        rid, t = int(m.group(1)), float(m.group(2))
        if rid not in ids:
            raise ScenarioError(f"--kill: robot {rid} is not in the fleet")
        out.append((rid, t))
    return out


def _fleet_data(args, robots: int, scenario) -> dict:
    """The fleet file ``fleet up`` (or ``fleet check --simulated``) runs: ``--fleet``'s (keys resolved inline) or
    one generated with the scenario's robot bodies; the options' faults (``--loss`` ..., when given) applied."""
    if args.fleet:
        fleet, keys = load_fleet(args.fleet)
        if getattr(args, "robots", None) is not None and args.robots != len(fleet.robots):
            raise ScenarioError(f"--robots: {args.robots} given, but {args.fleet} has {len(fleet.robots)} robots")
        data = fleet.model_dump(exclude_none=True)
        for sender in [data["central"], *(data[k] for k in ("camera", "world") if k in data), *data["robots"]]:
            sender.pop("key_file", None)
            sender["key"] = keys[sender["id"]].hex()
        if "world" not in data or "camera" not in data:
            generated = simulated_fleet(1)
            for k in ("world", "camera"):
                data.setdefault(k, generated[k])
    else:
        data = simulated_fleet(robots, body=scenario_body(scenario))
    faults = dict(data.get("faults", {}))
    for name in ("loss", "latency", "jitter"):
        v = getattr(args, name, None)
        if v is not None:
            faults[name] = v
    data["faults"] = faults
    parse_fleet(data, "--fleet")
    return data


def cmd_fleet_up(args) -> int:
    """``swarmshape fleet up SCENARIO --simulated``: world, robots and central controller on this machine."""
    from ..scenarios import load_scenario
    from ..sim import make_strategy

    _check_scale(args.time_scale, args.start_timeout)
    if not args.simulated:
        raise ScenarioError("--simulated: fleet up starts simulated robots only; on real robots run "
                            "'swarmshape fleet run' beside the robots' own nodes")
    if args.robots is not None and not 1 <= args.robots <= MAX_LOCAL_ROBOTS:
        raise ScenarioError(f"--robots: must be in 1..{MAX_LOCAL_ROBOTS}, got {args.robots}")
    base = load_scenario(args.scenario, list(args.set or []))
    robots = args.robots or (len(parse_fleet(read_yaml_file(args.fleet)).robots) if args.fleet else base.swarm.count)
    data = _fleet_data(args, robots, base)
    fleet = parse_fleet(data)
    keys = fleet.keys()
    scenario = fleet_scenario(base, fleet)
    strategy = make_strategy(scenario, args.strategy)
    seed = scenario.seed if args.seed is None else args.seed
    kills = parse_kill(args.kill, [r.id for r in fleet.robots])
    if args.camera == "synthetic":
        _need_opencv()
    _open_out(args)
    work = Path(tempfile.mkdtemp(prefix="swarmshape-fleet-"))
    try:
        path = write_fleet_file(data, work / "fleet.yaml")
        launcher = Launcher(path, args.scenario, overrides=list(args.set or []), robots=[r.id for r in fleet.robots],
                            seed=seed, time_scale=args.time_scale, camera=args.camera)
        clock = FleetClock(args.time_scale)
        launcher.start()
        try:
            result = run_central(scenario, fleet, keys, strategy, seed=seed, clock=clock,
                                 on_step=_killer(launcher, kills), start_timeout=args.start_timeout)
        except BaseException:
            for line in launcher.failed():
                print(f"fleet up: {line}")
            raise
        finally:
            launcher.stop()
        if not args.quiet:
            print(f"swarmshape fleet up: {scenario.name} with {strategy.name}, {len(fleet.robots)} simulated robots, "
                  f"time scale {args.time_scale:g}")
        _save(result, args, f"{scenario.name}-{strategy.name}-{seed}-fleet")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


def _killer(launcher: Launcher, kills: list[tuple[int, float]]) -> Callable[[Mission], None] | None:
    if not kills:
        return None
    pending = sorted(kills, key=lambda k: k[1])

    def on_step(mission: Mission) -> None:
        while pending and mission.plant.t >= pending[0][1]:
            rid, _ = pending.pop(0)
            launcher.kill(f"robot {rid}")

    return on_step
