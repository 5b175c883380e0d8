"""Frames per second of the overhead-camera localiser: 20 robots on a 1280 x 720 view of the 390 x 170 cm arena.

Usage::

    python benchmarks/bench_camera.py                     # 20 robots, 120 frames, detect every 3rd frame
    python benchmarks/bench_camera.py --robots 20 --frames 300 --detect-every 1 3 5

Frames are rendered first (robots moving 4 mm and about a degree a frame,
blur and noise as in the tests), then only :meth:`Localiser.locate` is
timed: median and p95 milliseconds per frame, frames per second, and the
p95 position [cm] and heading [°] errors against the rendered poses. With
``--detect-every k`` the markers are detected on every k-th frame and
tracked by Lucas–Kanade flow between.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from swarmshape.fleet.camera import ArenaMarkers, CameraView, Localiser, render_frame

ARENA = (3.9, 1.7)
MARKER = 0.10
BODY = 0.08


def frames(robots: int, count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    view = CameraView.overhead(*ARENA)
    markers = ArenaMarkers.inset(*ARENA, 0.08)
    cols = math.ceil(math.sqrt(robots * ARENA[0] / ARENA[1]))
    rows = math.ceil(robots / cols)
    gx, gy = np.meshgrid(np.linspace(0.4, ARENA[0] - 0.4, cols), np.linspace(0.3, ARENA[1] - 0.3, rows))
    xy = np.c_[gx.ravel(), gy.ravel()][:robots]
    th = rng.uniform(-np.pi, np.pi, robots)
    out = []
    for k in range(count):
        phase = 0.004 * (k % 40 if (k // 40) % 2 == 0 else 40 - k % 40)  # back and forth, never colliding
        moved = xy + phase * np.c_[np.cos(th), np.sin(th)]
        truth = {i + 1: (moved[i, 0], moved[i, 1], th[i] + 0.01 * k) for i in range(robots)}
        out.append((render_frame(view, truth, markers, marker_side=MARKER, body_radius=BODY, blur=1.0, noise=4.0,
                                 rng=rng), truth))
    return markers, out


def run(robots: int, count: int, every: int) -> dict:
    markers, data = frames(robots, count)
    loc = Localiser(range(1, robots + 1), markers, marker_side=MARKER, detect_every=every)
    times, pos, head = [], [], []
    for frame, truth in data:
        t0 = time.perf_counter()
        got, _ = loc.locate(frame)
        times.append(time.perf_counter() - t0)
        for r, (x, y, h) in got.items():
            pos.append(math.hypot(x - truth[r][0], y - truth[r][1]))
            head.append(abs(math.degrees(math.atan2(math.sin(h - truth[r][2]), math.cos(h - truth[r][2])))))
    ms = np.array(times[1:]) * 1e3  # the first frame warms OpenCV up
    return {"robots": robots, "detect_every": every, "ms_median": float(np.median(ms)),
            "ms_p95": float(np.percentile(ms, 95)), "fps": 1e3 / float(np.mean(ms)),
            "pos_p95_cm": 100 * float(np.percentile(pos, 95)), "head_p95_deg": float(np.percentile(head, 95)),
            "located": len(pos) / (robots * count)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=20)
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--detect-every", type=int, nargs="+", default=[1, 3])
    args = ap.parse_args()
    print("| robots | detect every | ms/frame median | p95 | frames/s | position p95 (cm) | heading p95 (°) | located |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for every in args.detect_every:
        r = run(args.robots, args.frames, every)
        print(f"| {r['robots']} | {r['detect_every']} | {r['ms_median']:.1f} | {r['ms_p95']:.1f} | {r['fps']:.0f} | "
              f"{r['pos_p95_cm']:.2f} | {r['head_p95_deg']:.2f} | {r['located']:.3f} |")


if __name__ == "__main__":
    main()
