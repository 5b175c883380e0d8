"""Frames per second of the replay page (``swarmshape view``) in headless Chromium, at 1,000 and 10,000 agents.

Usage::

    python benchmarks/bench_viewer.py RUN_DIR [RUN_DIR ...] [--seconds 3] [--chromium /usr/bin/chromium]

For each run directory: the page is written (``replay.html``), opened in
headless Chromium (Playwright) on a 1280 × 800 view, and played at 1×
with trails and regions on: the frames per second are the frames the page
drew over ``--seconds`` of playback (the browser's animation loop runs at
most at the display rate, 60 here). Then the draw alone: ``setFrame`` on
100 successive frames in one script, milliseconds per frame.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import time
from pathlib import Path

from swarmshape.exports import write_view


def measure(page, url: str, seconds: float) -> tuple[float, float, int]:
    page.goto(url)
    page.wait_for_function("window.swarmViewer !== undefined")
    page.evaluate("swarmViewer.setSpeed(1); swarmViewer.play()")
    time.sleep(0.5)
    d0, t0 = page.evaluate("swarmViewer.drawn"), time.perf_counter()
    time.sleep(seconds)
    d1, t1 = page.evaluate("swarmViewer.drawn"), time.perf_counter()
    page.evaluate("swarmViewer.pause()")
    ms = page.evaluate("""() => { const n = Math.min(100, swarmViewer.frames); const t = performance.now();
        for (let f = 0; f < n; f++) swarmViewer.setFrame(f); return (performance.now() - t) / n; }""")
    return (d1 - d0) / (t1 - t0), ms, page.evaluate("swarmViewer.frames")


def main(argv=None) -> int:
    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = ap.parse_args(argv)
    print("| run | agents | frames in the page | page MB | playback frames/s | draw ms/frame |")
    print("|---|---:|---:|---:|---:|---:|")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        for run in args.runs:
            with contextlib.redirect_stdout(io.StringIO()):
                html = write_view(Path(run), open_browser=False)
            fps, ms, frames = measure(page, html.resolve().as_uri(), args.seconds)
            agents = page.evaluate("window.swarmViewer && document.getElementById('summary').textContent")
            print(f"| {run} | {agents.split(' ')[0]} | {frames} | {html.stat().st_size / 1e6:.1f} | {fps:.0f} | "
                  f"{ms:.1f} |")
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
