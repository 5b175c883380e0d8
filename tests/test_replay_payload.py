"""The replay page's embedded data (no browser): compact arrays that decode to the run, thinned within budget."""

from __future__ import annotations

import base64
import json

import numpy as np

from swarmshape.cli import main
from swarmshape.record import load_run
from swarmshape.viz import replay


def _decode(b64: str, dtype) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype=np.dtype(dtype).newbyteorder("<"))


def test_positions_headings_and_packed_circles_decode_to_the_recorded_run(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "ch5-irregular-50", "--max-time", "6", "--out", str(out), "--no-plot", "--quiet"]) == 0
    r = load_run(out)
    d = replay.replay_payload(r)
    f, n = len(d["t"]), d["meta"]["agents"]
    x0, y0, x1, y1 = d["meta"]["box"]
    q = _decode(d["positions"], np.uint16).reshape(f, n, 2).astype(float)
    xy = np.stack([x0 + q[..., 0] / replay.U16 * (x1 - x0), y0 + q[..., 1] / replay.U16 * (y1 - y0)], axis=-1)
    step = max(x1 - x0, y1 - y0) / replay.U16
    assert np.abs(xy - r.frames["positions"]).max() <= step  # within one quantisation step
    h = _decode(d["headings"], np.uint8).reshape(f, n) / replay.U8 * 2 * np.pi
    dh = np.angle(np.exp(1j * (h - r.frames["headings"])))
    assert np.abs(dh).max() <= 2 * np.pi / replay.U8
    packed = _decode(d["packed"], np.float32).reshape(f, n, 2)  # the polygon strategy's packed circles
    assert np.array_equal(np.isnan(packed), np.isnan(r.frames["packed_circles"]))
    assert np.isfinite(packed).any()
    page = out / "page.html"
    replay.write_replay_html(r, page)
    text = page.read_text()
    embedded = text.split('type="application/json">', 1)[1].split("</script>", 1)[0]
    assert json.loads(embedded)["meta"]["scenario"] == "ch5-irregular-50"


def test_a_long_large_run_is_thinned_to_the_page_budget(monkeypatch):
    monkeypatch.setattr(replay, "MAX_AGENT_FRAMES", 1000)
    idx = replay._frame_index(800, 10)  # 8,000 agent-frames: 100 frames kept, evenly, first and last
    assert len(idx) == 100 and idx[0] == 0 and idx[-1] == 799
    assert np.array_equal(replay._frame_index(50, 10), np.arange(50))
