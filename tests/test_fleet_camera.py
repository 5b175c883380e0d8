"""The overhead-camera localiser on synthetic frames rendered from known poses (OpenCV, headless)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from swarmshape.fleet.camera import (  # noqa: E402
    ArenaMarkers,
    CameraView,
    Localiser,
    apply_homography,
    arena_homography,
    frames_from,
    marker_poses,
    render_frame,
    square_like,
)

#: Chapter 7's larger arena [m] seen on a 1280 x 720 view, SonPI-sized robots with 10 cm markers.
ARENA = (3.9, 1.7)
MARKER = 0.10
BODY = 0.08


def _swarm(rng, n: int = 20):
    """``n`` robots on a jittered grid (no two closer than two bodies), random headings."""
    gx, gy = np.meshgrid(np.linspace(0.45, ARENA[0] - 0.45, 5), np.linspace(0.35, ARENA[1] - 0.35, 4))
    xy = np.c_[gx.ravel(), gy.ravel()][:n] + rng.uniform(-0.05, 0.05, (n, 2))
    return xy, rng.uniform(-np.pi, np.pi, n)


def _errors(got: dict, truth: dict) -> tuple[list[float], list[float]]:
    pos = [math.hypot(x - truth[r][0], y - truth[r][1]) for r, (x, y, _) in got.items()]
    head = [abs(math.degrees(math.atan2(math.sin(h - truth[r][2]), math.cos(h - truth[r][2]))))
            for r, (_, _, h) in got.items()]
    return pos, head


def test_marker_poses_read_position_and_heading_from_the_corners():
    h = np.eye(3)
    # a 2 x 2 marker at (5, 5), its top edge toward +y (heading pi/2): OpenCV's corner order
    corners = np.array([[[4.0, 6.0], [6.0, 6.0], [6.0, 4.0], [4.0, 4.0]]])
    x, y, th = marker_poses(h, corners)[0]
    assert (x, y) == pytest.approx((5.0, 5.0)) and th == pytest.approx(math.pi / 2)
    assert square_like(corners, 2.0, 0.05).all()
    assert not square_like(corners * [1.0, 1.3], 2.0, 0.05).any()  # stretched: not the marker any more


def test_the_arena_homography_maps_the_corner_markers_back():
    view = CameraView.overhead(*ARENA)
    img = apply_homography(view.arena_to_image(), np.array([[0.5, 0.5], [3.0, 1.2]]))
    h = arena_homography(np.asarray(view.corners_px), np.array([[0, 0], [ARENA[0], 0], ARENA, [0, ARENA[1]]]))
    assert np.allclose(apply_homography(h, img), [[0.5, 0.5], [3.0, 1.2]], atol=1e-6)


def test_twenty_robots_are_located_within_a_centimetre_and_two_degrees_through_blur_and_noise():
    rng = np.random.default_rng(3)
    view = CameraView.overhead(*ARENA)  # perspective: the far edge 4 % narrower
    markers = ArenaMarkers.inset(*ARENA, 0.08)
    xy, th = _swarm(rng)
    loc = Localiser(range(1, 21), markers, marker_side=MARKER)
    pos, head = [], []
    for k in range(12):
        moved = xy + 0.004 * k * np.c_[np.cos(th), np.sin(th)]  # 4 mm and about 1 degree a frame
        truth = {i + 1: (moved[i, 0], moved[i, 1], th[i] + 0.02 * k) for i in range(20)}
        frame = render_frame(view, truth, markers, marker_side=MARKER, body_radius=BODY, blur=1.0, noise=4.0,
                             rng=rng)
        got, lost = loc.locate(frame)
        assert lost == [] and len(got) == 20
        p, hd = _errors(got, truth)
        pos += p
        head += hd
    assert np.percentile(pos, 95) <= 0.01
    assert np.percentile(head, 95) <= 2.0
    assert loc.report()["tracked"] > 0  # frames between detections were tracked by optical flow


def test_an_occluded_robot_is_tracked_then_reported_lost_and_found_again():
    rng = np.random.default_rng(4)
    view = CameraView.overhead(*ARENA)
    markers = ArenaMarkers.inset(*ARENA, 0.08)
    xy, th = _swarm(rng, 6)
    loc = Localiser(range(1, 7), markers, marker_side=MARKER, lost_after=3, detect_every=2)
    events = []
    for k in range(16):
        truth = {i + 1: (xy[i, 0] + 0.003 * k, xy[i, 1], th[i]) for i in range(6)}
        hidden = (2,) if 4 <= k < 10 else ()
        got, lost = loc.locate(render_frame(view, truth, markers, marker_side=MARKER, body_radius=BODY,
                                            occluded=hidden, rng=rng))
        events.append((2 in got, 2 in lost))
        others, _ = _errors({r: p for r, p in got.items() if r != 2}, truth)
        assert len(others) == 5 and max(others) <= 0.01  # the other robots are unaffected
        if 2 in got:
            assert _errors({2: got[2]}, truth)[0][0] <= 0.01  # never a wrong pose for the hidden one
    assert events[3] == (True, False)
    assert (False, True) in events[4:10]  # hidden long enough: reported lost
    assert events[-1] == (True, False)  # seen again


def test_no_pose_before_the_four_corner_markers_are_seen(tmp_path):
    rng = np.random.default_rng(5)
    view = CameraView.overhead(*ARENA)
    markers = ArenaMarkers.inset(*ARENA, 0.08)
    frame = render_frame(view, {1: (1.0, 1.0, 0.0)}, markers, marker_side=MARKER, rng=rng)
    frame[:, : view.width // 8] = 170  # the left corner markers covered
    got, lost = Localiser([1], markers, lost_after=1).locate(frame)
    assert got == {} and lost == [1]
    # frames from a folder of images, in name order
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"f{k:03d}.png"), frame)
    assert [t for t, _ in frames_from(str(tmp_path))] == [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match="no camera device or video file"):
        next(frames_from(str(tmp_path / "missing.mp4")))


def test_the_camera_command_publishes_the_poses_it_locates_to_the_fleet(tmp_path, capsys):
    pytest.importorskip("zenoh")
    pytest.importorskip("msgpack")
    import socket

    import yaml

    from swarmshape.cli import main
    from swarmshape.fleet.clock import FleetClock
    from swarmshape.fleet.config import load_fleet
    from swarmshape.fleet.launch import open_link
    from swarmshape.fleet.messages import CameraPoses

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    key = "00112233445566778899aabbccddeeff"
    fleet = {"fleet": "lab", "network": {"listen": [f"tcp/127.0.0.1:{port}"]},
             "central": {"id": 0, "key": key[:-2] + "00"},
             "camera": {"id": 900, "key": key[:-2] + "90", "rate": 20, "arena": list(ARENA)},
             "robots": [{"id": 1, "key": key[:-2] + "01"}, {"id": 2, "key": key[:-2] + "02"}]}
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(fleet))
    truth = {1: (1.0, 0.8, 0.3), 2: (2.5, 1.1, -2.0)}
    view, markers = CameraView.overhead(*ARENA), ArenaMarkers.inset(*ARENA, 0.08)
    rng = np.random.default_rng(6)
    (tmp_path / "frames").mkdir()
    for k in range(12):
        cv2.imwrite(str(tmp_path / "frames" / f"{k:03d}.png"),
                    render_frame(view, truth, markers, marker_side=MARKER, body_radius=BODY, rng=rng))
    parsed, keys = load_fleet(path)
    central = open_link(parsed, keys, "central", clock=FleetClock(1.0))
    try:
        assert main(["camera", "--fleet", str(path), "--source", str(tmp_path / "frames"), "--echo"]) == 0
        got, t0 = [], time.monotonic()
        while not got and time.monotonic() - t0 < 3.0:
            got = [m for m in central.poll() if isinstance(m, CameraPoses)]
            time.sleep(0.05)
    finally:
        central.close()
    printed = capsys.readouterr().out
    assert "12 frames, 24 poses sent" in printed
    first = next(ln for ln in printed.splitlines() if ln.startswith("frame 0:"))
    rid, x, y, h = first.split(":")[1].split(";")[0].split()
    assert rid == "1" and abs(float(x) - 100.0) < 1.0 and abs(float(y) - 80.0) < 1.0  # cm
    assert got and got[-1].sender == 900
    for rid, x, y, h in got[-1].poses:
        assert math.hypot(x - truth[rid][0], y - truth[rid][1]) <= 0.01
        assert abs(math.atan2(math.sin(h - truth[rid][2]), math.cos(h - truth[rid][2]))) <= math.radians(2)


def test_the_camera_command_names_what_is_missing(tmp_path, capsys):
    import yaml

    from swarmshape.cli import main

    key = "00112233445566778899aabbccddeeff"
    fleet = {"fleet": "lab", "central": {"id": 0, "key": key}, "camera": {"id": 900, "key": key[:-2] + "90"},
             "robots": [{"id": 1, "key": key[:-2] + "01"}]}
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(fleet))
    assert main(["camera", "--fleet", str(path), "--source", str(tmp_path)]) == 2
    assert "camera.arena" in capsys.readouterr().err
    fleet["camera"]["arena"] = [3.9, 1.7]
    path.write_text(yaml.safe_dump(fleet))
    assert main(["camera", "--fleet", str(path), "--source", str(tmp_path / "none.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("--source:") and len(err.splitlines()) == 1


def test_printed_markers_are_found_with_their_ids_at_their_physical_size(tmp_path, capsys):
    import yaml

    from swarmshape.cli import main
    from swarmshape.fleet.camera import PRINT_DPI, marker_images

    images = marker_images([1, 7], marker_side=0.10)
    assert sorted(images) == ["corner-0-id246.png", "corner-1-id247.png", "corner-2-id248.png",
                              "corner-3-id249.png", "robot-1.png", "robot-7.png"]
    side_px = round(100 / 25.4 * PRINT_DPI)  # 10 cm at 300 dpi
    assert images["robot-1.png"].shape[0] == side_px + 2 * round(0.25 * side_px)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_250))
    for name, img in images.items():
        _, ids, _ = detector.detectMarkers(cv2.resize(img, None, fx=0.25, fy=0.25))
        expected = int(name.split("id")[-1][:-4]) if name.startswith("corner") else int(name[6:-4])
        assert ids is not None and ids.ravel().tolist() == [expected]
    key = "00112233445566778899aabbccddeeff"
    fleet = {"fleet": "lab", "central": {"id": 0, "key": key}, "camera": {"id": 900, "key": key[:-2] + "90"},
             "robots": [{"id": 1, "key": key[:-2] + "01"}, {"id": 2, "key": key[:-2] + "02"}]}
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(fleet))
    out = tmp_path / "markers"
    assert main(["camera", "--fleet", str(path), "--markers", str(out)]) == 0
    assert len(list(out.glob("*.png"))) == 6 and "print at 100 % scale" in capsys.readouterr().out
    assert main(["camera", "--fleet", str(path), "--markers", str(out)]) == 2  # never into a used directory
    err = capsys.readouterr().err.strip()
    assert err.startswith("--markers:") and len(err.splitlines()) == 1


def test_the_synthetic_camera_reads_back_the_poses_it_renders():
    from swarmshape.fleet.camera import SyntheticCamera

    truth = {1: (0.6, 0.5, 0.2), 2: (2.0, 1.2, 2.8), 3: (3.3, 0.4, -1.4)}
    cam = SyntheticCamera(list(truth), ARENA, rng=np.random.default_rng(2))
    for _ in range(4):  # a detection, then LK-tracked frames
        got, lost = cam.locate(truth)
    pos, head = _errors(got, truth)
    assert sorted(got) == [1, 2, 3] and not lost
    assert max(pos) <= 0.01 and max(head) <= 2.0
    assert cam.report()["frames"] == 4
