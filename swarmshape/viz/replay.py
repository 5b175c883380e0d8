"""``swarmshape view RUN_DIR``: a self-contained replay page (``replay.html``) of a run.

The page works offline: no script or font is fetched, the run's data is
embedded in it. Arrays travel compactly as base64 of little-endian typed
arrays: positions as uint16 over the arena (a 200 m arena: 3 mm steps),
headings as uint8 over a turn, sensor ranges as uint16 over the sensor's
range, masks as bytes; frames are thinned evenly so that a page never holds
more than :data:`MAX_AGENT_FRAMES` agent-frames. The drawing, playback,
timeline and plots are the template's JavaScript (``replay_template.html``).
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["replay_payload", "write_replay_html", "MAX_AGENT_FRAMES", "PLOT_METRICS"]

#: Agent-frames a page holds at most (10,000 agents: 400 frames; 1,000 agents: 4,000).
MAX_AGENT_FRAMES = 4_000_000
#: The metric plots under the replay, when the run recorded them.
PLOT_METRICS = ("reached_fraction", "cohesion_index", "min_agent_distance", "region_area", "formation_error_7_1",
                "agent_collisions")
#: Step count of the quantised positions (uint16) and headings (uint8).
U16 = 65535
U8 = 255
TEMPLATE = Path(__file__).with_name("replay_template.html")


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes()).decode("ascii")


def _frame_index(n_frames: int, n_agents: int) -> np.ndarray:
    """The recorded frames the page keeps: all, or evenly spaced within :data:`MAX_AGENT_FRAMES`."""
    keep = max(2, min(n_frames, MAX_AGENT_FRAMES // max(1, n_agents)))
    return np.unique(np.linspace(0, n_frames - 1, keep).round().astype(int)) if n_frames > keep else np.arange(n_frames)


def _bounds(result) -> tuple[float, float, float, float]:
    """The region drawn: the arena, widened to every recorded position (agents may start outside it)."""
    pos = result.frames["positions"]
    lo = np.nanmin(pos.reshape(-1, 2), axis=0) if pos.size else np.zeros(2)
    hi = np.nanmax(pos.reshape(-1, 2), axis=0) if pos.size else np.ones(2)
    sc = result.scenario
    if sc is not None:
        lo = np.minimum(lo, 0.0)
        hi = np.maximum(hi, [float(sc.arena.width), float(sc.arena.height)])
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _quantise(xy: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    x0, y0, x1, y1 = box
    span = np.array([max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)])
    q = np.round((np.nan_to_num(xy, nan=x0) - [x0, y0]) / span * U16)
    return np.clip(q, 0, U16).astype(np.uint16)


def _series(result, idx: np.ndarray) -> dict:
    ts = result.timeseries
    out = {}
    if len(ts) and "t" in ts:
        out["t"] = [round(float(v), 4) for v in ts["t"]]
        for col in PLOT_METRICS:
            if col in ts and ts[col].notna().any():
                out[col] = [None if not math.isfinite(float(v)) else round(float(v), 5) for v in ts[col]]
    return out


def _sensors(result) -> dict | None:
    sc = result.scenario
    if sc is None:
        return None
    from ..world import ray_angles

    se = sc.sensors
    return {"angles": [float(a) for a in ray_angles(np.zeros(1), se.count, se.spacing, se.offset)[0]],
            "range_max": float(se.range_max)}


def replay_payload(result) -> dict:
    """The page's data: metadata, the world, the thinned frames (base64 arrays), events and metric series."""
    fr = result.frames
    pos = fr["positions"]
    f_all, n = pos.shape[0], pos.shape[1]
    idx = _frame_index(f_all, n)
    box = _bounds(result)
    sc = result.scenario
    data: dict = {
        "meta": {"scenario": result.summary.get("scenario"), "strategy": result.summary.get("strategy"),
                 "seed": result.summary.get("seed"), "agents": int(n), "frames": int(len(idx)),
                 "frames_recorded": int(f_all), "box": box,
                 "arena": [float(sc.arena.width), float(sc.arena.height)] if sc is not None else None,
                 "targets": np.asarray(sc.targets, float).tolist() if sc is not None else [],
                 "body_radius": float(sc.swarm.body_radius) if sc is not None else None,
                 "repulsion_radius": float(sc.swarm.repulsion_radius) if sc is not None else None,
                 "success": result.summary.get("success"), "mission_time": result.summary.get("mission_time")},
        "t": [round(float(v), 4) for v in fr["t"][idx]],
        "positions": _b64(_quantise(pos[idx], box)),
        "alive": _b64(fr["alive"][idx].astype(np.uint8)),
        "group": _b64(np.clip(fr["group"][idx], -1, 32766).astype(np.int16)),
        "regions": _b64(fr["regions"][idx].astype(np.float32)),  # NaN: no region in that slot
        "region_count": int(fr["regions"].shape[1]),
        "leaders": _b64(fr["leaders"][idx].astype(np.int32)),
        "obstacles": [np.asarray(p, float).round(4).tolist() for p in (result.world_polygons or [])],
        "events": result.events,
        "series": _series(result, idx),
        "sensors": _sensors(result),
    }
    if "headings" in fr:
        h = np.mod(fr["headings"][idx].astype(float), 2 * np.pi) / (2 * np.pi) * U8
        data["headings"] = _b64(np.round(h).astype(np.uint8))
    if "ranges" in fr and data["sensors"] is not None:
        r = fr["ranges"][idx].astype(float)
        q = np.where(np.isfinite(r), np.clip(r / data["sensors"]["range_max"], 0, 1) * (U16 - 1), U16)
        data["ranges"] = _b64(np.round(q).astype(np.uint16))
        data["rays"] = int(r.shape[2])
    if fr.get("region_outlines") is not None:
        data["outlines"] = _b64(fr["region_outlines"][idx].astype(np.float32))
        data["outline_points"] = int(fr["region_outlines"].shape[2])
    if fr.get("packed_circles") is not None:
        data["packed"] = _b64(fr["packed_circles"][idx].astype(np.float32))
    if fr.get("moving_refs") is not None and result.moving_shapes:
        data["moving_shapes"] = [np.asarray(s, float).round(4).tolist() for s in result.moving_shapes]
        data["moving_refs"] = _b64(fr["moving_refs"][idx].astype(np.float32))
    return data


def write_replay_html(result, path) -> int:
    """Write the replay page of ``result`` to ``path``; its size in bytes."""
    payload = json.dumps(replay_payload(result), separators=(",", ":"), default=_jsonable)
    payload = payload.replace("</", "<\\/")  # never closes the script element it sits in
    html = TEMPLATE.read_text(encoding="utf-8").replace("/*__SWARMSHAPE_DATA__*/null", payload)
    Path(path).write_text(html, encoding="utf-8")
    return len(html.encode("utf-8"))


def _jsonable(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
