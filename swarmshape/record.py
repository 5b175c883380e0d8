"""Recording, run results and the run-directory contract (docs/architecture.md).

A run directory holds ``summary.json``, ``timeseries.parquet``,
``trajectory.npz``, ``events.jsonl``, the resolved ``scenario.yaml``, the
shared occupancy map ``map.npz`` of a strategy following a route, a
simulated fleet's pose estimates beside the truth ``estimates.npz``, the
figures and the manifest ``.swarmshape-run.json`` naming them. It is written
to a staging sibling and renamed into place (:mod:`swarmshape.rundir`), so a
failure never leaves a half-written directory and no file swarmshape did not
write is ever deleted.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import metrics as M
from .regions.ellipse import cohesion_distance
from .rundir import RunDirWriter

__all__ = ["Recorder", "RunResult", "write_run", "load_run", "RUN_FILES"]

RUN_FILES = ("summary.json", "timeseries.parquet", "trajectory.npz", "events.jsonl", "scenario.yaml")
REGION_FIELDS = ("cx", "cy", "a", "b", "theta")
LAMBDA_MIN_MAX_AGENTS = 300
OUTLINE_POINTS = 64


def _resample_ring(verts: np.ndarray, k: int) -> np.ndarray:
    """``k`` points evenly spaced along a closed polygon ring (for polygon regions in frames)."""
    ring = np.vstack([verts, verts[:1]])
    seg = np.linalg.norm(np.diff(ring, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], k, endpoint=False)
    return np.stack([np.interp(t, s, ring[:, 0]), np.interp(t, s, ring[:, 1])], axis=1)


class Recorder:
    """Collects decimated float32 frames and per-frame metrics.

    Parameters
    ----------
    n
        Number of agents.
    r_s
        Region of repulsion ``r^s`` used by the pair metrics.
    n_obstacles
        Obstacle count for the obstacle-sensing index (Eq. 4.49).
    density_kind
        Which structural density the summary reports (``4.50``, ``5.13``, ``6.25``).
    """

    def __init__(self, *, n: int, r_s: float, n_obstacles: int, density_kind: str):
        self.n = n
        self.r_s = r_s
        self.n_obstacles = n_obstacles
        self.density_kind = density_kind
        self._rows: list[dict[str, Any]] = []
        self._t: list[float] = []
        self._pos: list[np.ndarray] = []
        self._alive: list[np.ndarray] = []
        self._reached: list[np.ndarray] = []
        self._group: list[np.ndarray] = []
        self._regions: list[np.ndarray] = []
        self._leaders: list[np.ndarray] = []
        self._moving: list[np.ndarray] = []
        self._outlines: list[np.ndarray | None] = []
        self._headings: list[np.ndarray] = []
        self._ranges: list[np.ndarray | None] = []
        self._packed: list[np.ndarray | None] = []

    def record(self, t, state, plan, reading, path, working, reached, obstacle_collisions, agent_collisions, world=None):
        """Store one frame and its metrics row."""
        regions = plan.regions if plan is not None else []
        reg = np.full((max(1, len(regions)), 5), np.nan, dtype=np.float32)
        for k, r in enumerate(regions):
            reg[k] = (r.center[0], r.center[1], r.a, r.b, r.theta)
        row = self._metrics_row(t, state.positions, regions, reading, working, reached)
        row["obstacle_collisions"] = int(obstacle_collisions)
        row["agent_collisions"] = int(agent_collisions)
        row["path_length_mean"] = float(path[working].mean()) if np.any(working) else float("nan")
        row["tvi"] = M.travel_variance_index(path[working]) if np.any(working) else float("nan")
        row["n_regions"] = len(regions)
        area = float(sum(r.area for r in regions)) if regions else float("nan")
        row["region_area"] = area
        for k, name in enumerate(REGION_FIELDS):
            row[f"region_{name}"] = float(reg[0, k])
        n_w = int(np.count_nonzero(working)) if np.any(working) else 0
        row["unused_area"] = M.unused_area(area, n_w, self.r_s) if regions else float("nan")
        if plan is not None:
            for key, value in plan.info.items():
                row[key] = float(value)
        self._rows.append(row)
        self._store_frame(t, state.positions, plan, regions, reg, working, reached, world)
        self._store_sensing(state, reading)

    def _store_sensing(self, state, reading) -> None:
        """Keep the frame's headings, and its sensor ranges (float16) while a frame's fit :data:`RANGES_PER_FRAME`."""
        self._headings.append(np.asarray(state.headings, dtype=np.float32).copy())
        keep = reading is not None and reading.ranges.size <= RANGES_PER_FRAME
        self._ranges.append(np.asarray(reading.ranges, dtype=np.float16) if keep else None)

    def _metrics_row(self, t, x, regions, reading, working, reached) -> dict[str, Any]:
        """The frame's swarm metrics: pair metrics, cohesion, lambda_min, sensing (Chs. 3-6)."""
        xw = x[working] if np.any(working) else x[:0]
        row: dict[str, Any] = {
            "t": float(t),
            "working": int(np.sum(working)),
            "reached_fraction": float(reached[working].mean()) if np.any(working) else 0.0,
        }
        R_s = cohesion_distance(regions[0].a, regions[0].b, len(xw)) if regions else self.r_s
        row.update(M.pair_metrics(xw, self.r_s, R_s))
        row["cohesion_index"] = M.cohesion_index(xw, self.r_s)
        row["lambda_min"] = (
            M.distance_matrix_lambda_min(xw, self.r_s) if len(xw) <= LAMBDA_MIN_MAX_AGENTS else float("nan")
        )
        row["soi"] = (
            M.obstacle_sensing_index(reading.hit_ids, self.n_obstacles)
            if reading is not None and reading.hit_ids is not None
            else float("nan")
        )
        row["sensed_fraction"] = float(np.mean(np.any(np.isfinite(reading.ranges), axis=1))) if reading is not None else 0.0
        # normalised obstacle density from the sensing (Fig. 5.10): fraction of rays that hit
        row["obstacle_density"] = float(np.mean(np.isfinite(reading.ranges))) if reading is not None else 0.0
        # nearest pair of the frame, looked for within 4 r_s (NaN when none is that close)
        row["min_agent_distance"] = M.min_pair_distance(x, upper=4 * self.r_s)
        return row

    def _store_frame(self, t, x, plan, regions, reg, working, reached, world) -> None:
        """Keep the frame's positions, masks, groups, regions, leaders, moving obstacles and outlines."""
        self._t.append(float(t))
        self._pos.append(x.astype(np.float32))
        self._alive.append(np.asarray(working, dtype=bool).copy())
        self._reached.append(np.asarray(reached, dtype=bool).copy())
        group = plan.group if plan is not None else np.zeros(self.n, dtype=np.int64)
        self._group.append(np.asarray(group, dtype=np.int16))
        self._regions.append(reg)
        leaders = plan.leaders if plan is not None else np.array([-1])
        self._leaders.append(np.asarray(leaders, dtype=np.int32))
        if world is not None and world.moving:
            self._moving.append(np.array([m.ref for m in world.moving], dtype=np.float32))
        outlines = None
        if any(r.vertices is not None for r in regions):
            outlines = np.full((len(regions), OUTLINE_POINTS, 2), np.nan, dtype=np.float32)
            for k, r in enumerate(regions):
                if r.vertices is not None and len(r.vertices) >= 3:
                    outlines[k] = _resample_ring(np.asarray(r.vertices, float), OUTLINE_POINTS)
        self._outlines.append(outlines)
        # a polygon region's members are driven to its packed circles (Eq. 5.10): their goals are the circles
        polygon = plan is not None and any(r.kind == "polygon" for r in regions)
        self._packed.append(np.where((plan.group >= 0)[:, None], plan.goals, np.nan).astype(np.float32)
                            if polygon else None)

    def timeseries(self) -> pd.DataFrame:
        return pd.DataFrame(self._rows)

    def frames(self) -> dict[str, np.ndarray]:
        f = len(self._t)
        rmax = max((len(r) for r in self._regions), default=1)
        regions = np.full((f, rmax, 5), np.nan, dtype=np.float32)
        leaders = np.full((f, rmax), -1, dtype=np.int32)
        for k, (r, ld) in enumerate(zip(self._regions, self._leaders, strict=True)):
            regions[k, : len(r)] = r
            leaders[k, : len(ld)] = ld[:rmax]
        out = {
            "t": np.asarray(self._t, dtype=np.float64),
            "positions": np.stack(self._pos) if f else np.zeros((0, self.n, 2), np.float32),
            "alive": np.stack(self._alive) if f else np.zeros((0, self.n), bool),
            "reached": np.stack(self._reached) if f else np.zeros((0, self.n), bool),
            "group": np.stack(self._group) if f else np.zeros((0, self.n), np.int16),
            "regions": regions,
            "leaders": leaders,
        }
        if f:
            out["headings"] = np.stack(self._headings)
            if all(r is not None for r in self._ranges) and len({r.shape for r in self._ranges}) == 1:
                out["ranges"] = np.stack(self._ranges)
        if self._moving:
            out["moving_refs"] = np.stack(self._moving)
        if any(o is not None for o in self._outlines):
            outl = np.full((f, rmax, OUTLINE_POINTS, 2), np.nan, dtype=np.float32)
            for k, o in enumerate(self._outlines):
                if o is not None:
                    outl[k, : len(o)] = o
            out["region_outlines"] = outl
        if any(p is not None for p in self._packed):
            out["packed_circles"] = np.stack([p if p is not None else np.full((self.n, 2), np.nan, np.float32)
                                              for p in self._packed])
        return out


#: Sensor ranges kept per recorded frame at most (agents × rays; float16, 8 KB): larger swarms' ranges are not
#: recorded (a 10,000-agent run's would be 160 MB over 1,000 frames).
RANGES_PER_FRAME = 4096


@dataclass
class RunResult:
    """The result of one run: summary, per-frame metrics, frames and events."""

    summary: dict[str, Any]
    timeseries: pd.DataFrame
    frames: dict[str, np.ndarray]
    events: list[dict[str, Any]]
    scenario: Any = None
    world_polygons: list[np.ndarray] | None = None
    moving_shapes: list[np.ndarray] | None = None
    path_lengths: np.ndarray | None = None
    #: the strategy's shared occupancy map (``map.npz``; :meth:`swarmshape.nav.Route.arrays`), None without a route
    occupancy: dict[str, np.ndarray] | None = None
    #: a simulated fleet's pose estimates beside the truth (``estimates.npz``;
    #: :meth:`swarmshape.fleet.estimates.EstimateLog.arrays`), None elsewhere
    estimates: dict[str, np.ndarray] | None = None

    def to_dataframe(self) -> pd.DataFrame:
        """Per-recorded-step metrics and region parameters."""
        return self.timeseries

    def plot(self, kind: str = "trajectory", path: str | Path | None = None, **kw):
        """Draw a figure (``trajectory``, ``metrics``, ``region``, ``formation``); matplotlib is imported here only."""
        from .viz import figures

        makers = {
            "trajectory": figures.trajectory_figure,
            "metrics": figures.metrics_figure,
            "region": figures.region_figure,
            "formation": figures.formation_figure,
        }
        if kind not in makers:
            raise ValueError(f"unknown figure kind {kind!r}; expected one of {', '.join(makers)}")
        fig = makers[kind](self, **kw)
        if path is not None:
            fig.savefig(path, dpi=130)
        return fig

    def animate(self, path: str | Path, **kw) -> None:
        """Write an animated GIF of the run (see :func:`swarmshape.viz.animation.animate`)."""
        from .viz.animation import animate

        animate(self, path, **kw)

    def save(self, out_dir: str | Path, plot: bool = True, animate: bool = False, writer=None) -> Path:
        """Write the run directory (see :func:`write_run`)."""
        return write_run(self, out_dir, plot=plot, animate=animate, writer=writer)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_run(
    result: RunResult,
    out_dir: str | Path,
    plot: bool = True,
    animate: bool = False,
    writer: RunDirWriter | None = None,
) -> Path:
    """Write a run directory atomically, never deleting a file swarmshape did not write.

    The outputs are written into a staging directory beside ``out_dir`` and
    swapped into place (:class:`~swarmshape.rundir.RunDirWriter`): an
    existing ``out_dir`` is replaced only when it is empty or an earlier run
    directory holding nothing but its manifest's files; anything else is
    refused with a one-line :class:`~swarmshape.errors.ScenarioError`.
    ``writer`` is one already opened (the command line opens it before the
    run, so a bad ``--out`` fails at once). ``animate`` adds ``animation.gif``.
    """
    writer = writer if writer is not None else RunDirWriter(out_dir)
    tmp = writer.staging if writer.staging is not None else writer.open()
    try:
        _write_outputs(result, tmp, plot=plot, animate=animate)
        return writer.commit()
    except BaseException:
        writer.abort()
        raise


def _write_outputs(result: RunResult, tmp: Path, plot: bool, animate: bool) -> None:
    """Every file of the run directory, written into ``tmp``."""
    import yaml

    with open(tmp / "summary.json", "w", encoding="utf-8") as fh:
        json.dump(result.summary, fh, indent=2, default=_json_default)
        fh.write("\n")
    result.timeseries.to_parquet(tmp / "timeseries.parquet", index=False)
    arrays = dict(result.frames)
    arrays["events"] = np.array([json.dumps(e, default=_json_default) for e in result.events], dtype=str)
    if result.path_lengths is not None:
        arrays["path_lengths"] = np.asarray(result.path_lengths, dtype=np.float32)
    np.savez_compressed(tmp / "trajectory.npz", **arrays)
    if result.occupancy is not None:
        np.savez_compressed(tmp / "map.npz", **result.occupancy)
    if result.estimates is not None:
        np.savez_compressed(tmp / "estimates.npz", **result.estimates)
    with open(tmp / "events.jsonl", "w", encoding="utf-8") as fh:
        for e in result.events:
            fh.write(json.dumps(e, default=_json_default) + "\n")
    if result.scenario is not None:
        with open(tmp / "scenario.yaml", "w", encoding="utf-8") as fh:
            yaml.safe_dump(result.scenario.model_dump(mode="json", exclude_none=True), fh, sort_keys=False)
    if plot:
        _write_figures(result, tmp)
    if animate:
        result.animate(tmp / "animation.gif")


def _write_figures(result: RunResult, tmp: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    kinds = ["trajectory", "metrics"]
    ts = result.timeseries
    if "region_area" in ts and ts["region_area"].notna().any():
        kinds.append("region")
    if "formation_error_4_22" in ts and ts["formation_error_4_22"].notna().any():
        kinds.append("formation")
    for kind in kinds:
        fig = result.plot(kind)
        fig.savefig(tmp / f"{kind}.png", dpi=130)
        plt.close(fig)


def load_run(run_dir: str | Path) -> RunResult:
    """Read a run directory back into a :class:`RunResult`."""
    from .config import parse_scenario, read_yaml

    d = Path(run_dir)
    summary = json.loads((d / "summary.json").read_text(encoding="utf-8"))
    series = pd.read_parquet(d / "timeseries.parquet")
    with np.load(d / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files}
    events = [json.loads(s) for s in arrays.pop("events", np.array([], dtype=str)).tolist()]
    path_lengths = arrays.pop("path_lengths", None)
    occupancy = None
    if (d / "map.npz").exists():
        with np.load(d / "map.npz") as z:
            occupancy = {k: z[k] for k in z.files}
    estimates = None
    if (d / "estimates.npz").exists():
        with np.load(d / "estimates.npz") as z:
            estimates = {k: z[k] for k in z.files}
    scenario = parse_scenario(read_yaml(d / "scenario.yaml")) if (d / "scenario.yaml").exists() else None
    polys = None
    moving = None
    if scenario is not None:
        from .world import World

        w = World(scenario)
        polys = w.static_polygons
        moving = [m.base for m in w.moving] or None
    return RunResult(summary, series, arrays, events, scenario, polys, moving, path_lengths, occupancy, estimates)
