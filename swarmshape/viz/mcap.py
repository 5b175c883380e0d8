"""A run as an MCAP file with Foxglove schemas (protobuf), for Foxglove and other MCAP tools.

``swarmshape export RUN_DIR --mcap`` writes ``replay.mcap``; its topics, all
in the frame ``world`` (the scenario's units; time from 0 at the run's start):

========================  ===================  ===============================================
topic                     schema               what
========================  ===================  ===============================================
``/world``                ``SceneUpdate``      the arena's walls and static obstacles (once)
``/moving_obstacles``     ``SceneUpdate``      each moving obstacle's outline, every frame
``/regions``              ``SceneUpdate``      the virtual regions (ellipses, polygon outlines)
``/agents``               ``PosesInFrame``     every agent's pose (position, heading)
``/agents/failed``        ``PosesInFrame``     the agents that have failed
``/agent_<i>/scan``       ``LaserScan``        agent ``i``'s sensor ranges (when recorded;
                                               for at most :data:`SCAN_AGENTS` agents)
``/events``               ``Log``              splits, merges, failures, formation switches
========================  ===================  ===============================================
"""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["write_mcap", "TOPICS", "SCAN_AGENTS", "FRAME_ID"]

#: The frame every message is in.
FRAME_ID = "world"
#: Agents whose scans are written at most (one channel each).
SCAN_AGENTS = 100
#: Points of an ellipse region's outline.
ELLIPSE_POINTS = 64
#: Outline width [scenario units] in the scene.
LINE_WIDTH = 0.05
TOPICS = ("/world", "/moving_obstacles", "/regions", "/agents", "/agents/failed", "/events")


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _stamp(t: float):
    from google.protobuf.timestamp_pb2 import Timestamp

    ns = _ns(t)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _loop(entity_id: str, ring: np.ndarray, t: float, rgba: tuple[float, float, float, float]):
    """A ``SceneEntity`` with one closed line through ``ring`` ``(K, 2)``."""
    from foxglove_schemas_protobuf.Color_pb2 import Color
    from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
    from foxglove_schemas_protobuf.Point3_pb2 import Point3
    from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity

    line = LinePrimitive(type=LinePrimitive.LINE_LOOP, thickness=LINE_WIDTH, color=Color(r=rgba[0], g=rgba[1],
                         b=rgba[2], a=rgba[3]), points=[Point3(x=float(x), y=float(y), z=0.0) for x, y in ring])
    return SceneEntity(timestamp=_stamp(t), frame_id=FRAME_ID, id=entity_id, lines=[line])


def _poses(positions: np.ndarray, headings: np.ndarray, t: float):
    """``PosesInFrame`` of agents at ``positions`` ``(K, 2)`` facing ``headings`` ``(K,)`` [rad]."""
    from foxglove_schemas_protobuf.Pose_pb2 import Pose
    from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
    from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
    from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

    half = 0.5 * np.asarray(headings, dtype=float)
    poses = [Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=0.0),
                  orientation=Quaternion(x=0.0, y=0.0, z=float(math.sin(h)), w=float(math.cos(h))))
             for p, h in zip(positions, half, strict=True)]
    return PosesInFrame(timestamp=_stamp(t), frame_id=FRAME_ID, poses=poses)


def _region_rings(frames: dict, f: int) -> list[np.ndarray]:
    """The outline of every region of frame ``f``: a polygon's, or points on the ellipse."""
    out = []
    outlines = frames.get("region_outlines")
    s = np.linspace(0, 2 * np.pi, ELLIPSE_POINTS, endpoint=False)
    for r, reg in enumerate(frames["regions"][f]):
        if not np.all(np.isfinite(reg)):
            continue
        if outlines is not None and np.all(np.isfinite(outlines[f, r])):
            out.append(np.asarray(outlines[f, r], dtype=float))
            continue
        cx, cy, a, b, th = (float(v) for v in reg)
        x, y = a * np.cos(s), b * np.sin(s)
        out.append(np.c_[cx + math.cos(th) * x - math.sin(th) * y, cy + math.sin(th) * x + math.cos(th) * y])
    return out


def _scan_geometry(scenario) -> tuple[float, float] | None:
    """Start and end angle [rad, relative to the heading] of the scenario's evenly spaced rays."""
    if scenario is None:
        return None
    from ..world import ray_angles

    se = scenario.sensors
    a = ray_angles(np.zeros(1), se.count, se.spacing, se.offset)[0]
    return float(a[0]), float(a[-1])


def write_mcap(result, path) -> dict[str, int]:
    """Write ``result`` (a :class:`~swarmshape.record.RunResult`) as MCAP; messages written per topic."""
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap_protobuf.writer import Writer

    fr = result.frames
    t, pos = fr["t"], fr["positions"]
    heads = fr.get("headings", np.zeros(pos.shape[:2], dtype=np.float32))
    counts: dict[str, int] = {}

    with open(path, "wb") as fh:
        writer = Writer(fh)

        def put(topic: str, message, time: float) -> None:
            writer.write_message(topic, message, log_time=_ns(time), publish_time=_ns(time))
            counts[topic] = counts.get(topic, 0) + 1

        t0 = float(t[0]) if len(t) else 0.0
        put("/world", SceneUpdate(entities=_world_entities(result, t0)), t0)
        scan = _scan_geometry(result.scenario) if "ranges" in fr else None
        for f in range(len(t)):
            tf = float(t[f])
            alive = fr["alive"][f]
            put("/agents", _poses(pos[f][alive], heads[f][alive], tf), tf)
            put("/agents/failed", _poses(pos[f][~alive], heads[f][~alive], tf), tf)
            rings = _region_rings(fr, f)
            put("/regions", SceneUpdate(entities=[_loop(f"region_{k}", ring, tf, (1.0, 0.2, 0.2, 1.0))
                                                  for k, ring in enumerate(rings)]), tf)
            if fr.get("moving_refs") is not None and result.moving_shapes:
                ents = [_loop(f"moving_{k}", shape + ref, tf, (1.0, 0.4, 0.0, 1.0))
                        for k, (shape, ref) in enumerate(zip(result.moving_shapes, fr["moving_refs"][f], strict=False))]
                put("/moving_obstacles", SceneUpdate(entities=ents), tf)
            if scan is not None:
                _put_scans(put, fr, f, scan, tf)
        for ev in result.events:
            put("/events", _log(ev), float(ev.get("t", t0) or t0))
        writer.finish()
    return counts


def _world_entities(result, t: float) -> list:
    """The arena's walls and every static obstacle as closed lines."""
    ents = []
    sc = result.scenario
    if sc is not None:
        w, h = float(sc.arena.width), float(sc.arena.height)
        ents.append(_loop("arena", np.array([[0, 0], [w, 0], [w, h], [0, h]], float), t, (0.6, 0.6, 0.6, 1.0)))
    for k, poly in enumerate(result.world_polygons or []):
        ents.append(_loop(f"obstacle_{k}", np.asarray(poly, dtype=float), t, (0.2, 0.2, 0.2, 1.0)))
    return ents


def _put_scans(put, fr: dict, f: int, scan: tuple[float, float], t: float) -> None:
    """Each of the first :data:`SCAN_AGENTS` agents' ranges of frame ``f`` as a ``LaserScan`` at its pose."""
    from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan
    from foxglove_schemas_protobuf.Pose_pb2 import Pose
    from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
    from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

    ranges = fr["ranges"][f].astype(float)
    pos, heads = fr["positions"][f], fr["headings"][f]
    for i in range(min(SCAN_AGENTS, len(pos))):
        h = 0.5 * float(heads[i])
        pose = Pose(position=Vector3(x=float(pos[i, 0]), y=float(pos[i, 1]), z=0.0),
                    orientation=Quaternion(x=0.0, y=0.0, z=math.sin(h), w=math.cos(h)))
        put(f"/agent_{i}/scan", LaserScan(timestamp=_stamp(t), frame_id=FRAME_ID, pose=pose, start_angle=scan[0],
                                          end_angle=scan[1], ranges=[float(r) for r in ranges[i]]), t)


def _log(event: dict):
    """An event of ``events.jsonl`` as a Foxglove ``Log`` (its kind first, then its fields as JSON)."""
    from foxglove_schemas_protobuf.Log_pb2 import Log

    kind = str(event.get("kind", event.get("type", "event")))
    level = Log.WARNING if "fail" in kind or "lost" in kind else Log.INFO
    return Log(timestamp=_stamp(float(event.get("t", 0.0) or 0.0)), level=level, name="swarmshape",
               message=f"{kind}: {json.dumps(event, default=str)}")
