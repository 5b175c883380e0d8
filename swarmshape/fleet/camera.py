"""The overhead-camera localiser (Sec. 7.3.1): ArUco markers, the arena's homography, Lucas–Kanade tracking.

The thesis localises its robots with an overhead camera and pyramidal
Lucas–Kanade optical flow; here (OpenCV, headless):

* the **arena** is found from four ArUco corner markers whose centres lie at
  known arena points (:class:`ArenaMarkers`); their image centres give the
  homography from image pixels to arena metres
  (:func:`arena_homography`, ``cv2.getPerspectiveTransform``);
* each **robot** carries an ArUco marker (its id is the robot's), printed
  with its top edge toward the robot's heading; a detection gives the
  marker's four corners, whose mean (mapped to the arena) is the robot's
  position and whose top edge's direction is its heading
  (:func:`marker_poses`);
* between detections every robot's corners are **tracked** with pyramidal
  Lucas–Kanade optical flow (``cv2.calcOpticalFlowPyrLK``) from the last
  frame, so a robot whose marker is blurred or partly hidden for a few
  frames keeps its pose; a robot neither detected nor tracked for
  ``lost_after`` frames is reported lost (:class:`Localiser`).

Frames come from a camera device, a video file or a folder of images
(:func:`frames_from`); :func:`render_frame` draws synthetic frames from known
poses (perspective, blur, noise, occluded robots) for tests and benchmarks;
:class:`SyntheticCamera` renders a simulated fleet's true poses and reads
them back with the localiser (``fleet world --camera synthetic``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ArenaMarkers", "CameraView", "SyntheticCamera", "arena_homography", "marker_poses", "Localiser", "render_frame",
           "frames_from", "to_image", "marker_images", "apply_homography", "square_like", "DICTIONARY"]

#: The ArUco dictionary of the corner and robot markers (4×4 bits, 250 ids).
DICTIONARY = "DICT_4X4_250"
#: Corner markers' ids, counter-clockwise from the arena's origin corner (ids past any robot's).
CORNER_IDS = (246, 247, 248, 249)
#: Lucas–Kanade window [px] and pyramid levels.
LK_WINDOW = 21
LK_LEVELS = 3
#: A tracked corner whose forward-backward error exceeds this [px] is dropped (the track is not trusted).
LK_MAX_ERROR = 1.0
#: Half window [px] of the sub-pixel refinement that snaps a tracked corner back onto the marker's corner
#: (LK's small errors would otherwise add up from frame to frame); ArUco's own corner refinement uses 5.
SUBPIX_HALF_WINDOW = 5
#: A tracked marker whose corners, mapped to the arena, no longer make a square of its side within this
#: fraction (sides and diagonals) is dropped: something covers part of it and the flow slid off its corners.
SHAPE_TOLERANCE = 0.1


def _aruco():
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2, dictionary, cv2.aruco.ArucoDetector(dictionary, params)


@dataclass(frozen=True)
class ArenaMarkers:
    """Where the corner markers' centres are in the arena [m] (``(4, 2)``, ids :data:`CORNER_IDS` in order)."""

    centres: tuple[tuple[float, float], ...]

    @classmethod
    def inset(cls, width: float, height: float, inset: float) -> ArenaMarkers:
        """Markers ``inset`` inside each corner of a ``width`` × ``height`` arena."""
        return cls(((inset, inset), (width - inset, inset), (width - inset, height - inset), (inset, height - inset)))


def arena_homography(image_points: np.ndarray, arena_points: np.ndarray) -> np.ndarray:
    """The 3×3 homography from image pixels to arena metres through four point pairs."""
    import cv2

    return cv2.getPerspectiveTransform(np.asarray(image_points, np.float32), np.asarray(arena_points, np.float32))


def apply_homography(h: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """Points ``(..., 2)`` mapped through the 3×3 homography ``h`` (image → arena, or back)."""
    p = np.asarray(pixels, dtype=float)
    flat = p.reshape(-1, 2)
    q = np.c_[flat, np.ones(len(flat))] @ h.T
    return (q[:, :2] / q[:, 2:3]).reshape(p.shape)


def marker_poses(h: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Poses ``(M, 3)`` [m, m, rad] of markers from their image corners ``(M, 4, 2)`` (OpenCV's order).

    The position is the mean of the corners mapped to the arena. The
    heading is the marker's "up" (corners 0–1 are its top edge) in the arena
    frame, from all four edges: the bottom-to-top edges plus the left-to-right
    edges turned a quarter turn counter-clockwise.
    """
    c = apply_homography(h, corners)  # (M, 4, 2)
    centre = c.mean(axis=1)
    up = (c[:, 0] + c[:, 1]) - (c[:, 3] + c[:, 2])
    right = (c[:, 1] - c[:, 0]) + (c[:, 2] - c[:, 3])
    d = up + np.stack([-right[:, 1], right[:, 0]], axis=1)
    return np.c_[centre, np.arctan2(d[:, 1], d[:, 0])]


def square_like(corners: np.ndarray, side: float, tolerance: float) -> np.ndarray:
    """``(M,)``: whether each ``(4, 2)`` corner ring is a square of ``side`` (sides and diagonals within ``tolerance``)."""
    c = np.asarray(corners, dtype=float)
    sides = np.linalg.norm(c - np.roll(c, -1, axis=1), axis=2)  # (M, 4)
    diags = np.linalg.norm(c[:, [0, 1]] - c[:, [2, 3]], axis=2)  # (M, 2)
    ok_s = np.all(np.abs(sides / side - 1.0) <= tolerance, axis=1)
    ok_d = np.all(np.abs(diags / (side * math.sqrt(2.0)) - 1.0) <= tolerance, axis=1)
    return ok_s & ok_d


class Localiser:
    """Robot poses from overhead frames: ArUco detections, the arena homography, LK tracking between them.

    Parameters
    ----------
    robots
        The robot ids (= their markers' ids) to report.
    arena
        :class:`ArenaMarkers`: the corner markers' arena positions.
    lost_after
        Frames without a detection or a trusted track after which a robot is reported lost.
    detect_every
        Markers are detected on every ``detect_every``-th frame (and the
        first); the frames between are tracked by LK flow alone, which is
        what makes 20 robots at the camera's rate affordable.
    marker_side
        The robots' markers' side [m]; a track whose corners no longer make
        such a square (:data:`SHAPE_TOLERANCE`) is dropped. None: not checked.
    """

    def __init__(self, robots, arena: ArenaMarkers, *, lost_after: int = 5, detect_every: int = 3,
                 marker_side: float | None = None):
        self.robots = [int(r) for r in robots]
        self.arena = arena
        self.marker_side = marker_side
        self.lost_after = int(lost_after)
        self.detect_every = int(detect_every)
        self.cv2_, _, self.detector_ = _aruco()
        self.h_: np.ndarray | None = None
        self.prev_: np.ndarray | None = None
        self.corners_: dict[int, np.ndarray] = {}  # robot id -> (4, 2) image corners in the last frame
        self.missed_: dict[int, int] = {r: self.lost_after for r in self.robots}
        self.stats_ = {"frames": 0, "detected": 0, "tracked": 0, "lost": 0}

    def _update_homography(self, ids: np.ndarray, corners: np.ndarray) -> None:
        found = {int(i): c.mean(axis=0) for i, c in zip(ids, corners, strict=True) if int(i) in CORNER_IDS}
        if len(found) == 4:
            img = np.array([found[i] for i in CORNER_IDS])
            self.h_ = arena_homography(img, np.asarray(self.arena.centres, dtype=float))

    def _track(self, gray: np.ndarray, missing: list[int]) -> dict[int, np.ndarray]:
        """Corners of ``missing`` robots carried from the last frame by LK flow (forward-backward checked)."""
        have = [r for r in missing if r in self.corners_]
        if self.prev_ is None or not have:
            return {}
        cv2 = self.cv2_
        p0 = np.concatenate([self.corners_[r] for r in have]).astype(np.float32).reshape(-1, 1, 2)
        lk = {"winSize": (LK_WINDOW, LK_WINDOW), "maxLevel": LK_LEVELS}
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(self.prev_, gray, p0, None, **lk)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(gray, self.prev_, p1, None, **lk)
        good = (st1.ravel() == 1) & (st2.ravel() == 1) & (np.linalg.norm((back - p0).reshape(-1, 2), axis=1)
                                                          < LK_MAX_ERROR)
        good = good.reshape(len(have), 4).all(axis=1)
        if not good.any():
            return {}
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 0.01)
        win = (SUBPIX_HALF_WINDOW, SUBPIX_HALF_WINDOW)
        p1 = cv2.cornerSubPix(gray, p1.reshape(-1, 1, 2), win, (-1, -1), criteria).reshape(len(have), 4, 2)
        if self.marker_side is not None and self.h_ is not None:
            good &= square_like(apply_homography(self.h_, p1), self.marker_side, SHAPE_TOLERANCE)
        return {r: p1[k].astype(float) for k, r in enumerate(have) if good[k]}

    def locate(self, frame: np.ndarray) -> tuple[dict[int, tuple[float, float, float]], list[int]]:
        """One frame: ``{robot: (x, y, heading)}`` [m, m, rad] of the robots seen or tracked, and the lost ones.

        A robot neither detected nor tracked has no pose this frame; after
        ``lost_after`` such frames it is listed as lost. Before the four
        corner markers have been seen together no pose is known.
        """
        cv2 = self.cv2_
        gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        seen = self._detect(gray) if self.h_ is None or self.stats_["frames"] % self.detect_every == 0 else {}
        tracked = self._track(gray, [r for r in self.robots if r not in seen])
        self.stats_["frames"] += 1
        self.stats_["detected"] += len(seen)
        self.stats_["tracked"] += len(tracked)
        now = {**tracked, **seen}
        for r in self.robots:
            self.missed_[r] = 0 if r in now else self.missed_[r] + 1
        self.corners_ = now
        self.prev_ = gray
        lost = [r for r in self.robots if self.missed_[r] >= self.lost_after]
        self.stats_["lost"] += len(lost)
        if self.h_ is None:
            return {}, list(self.robots)  # no arena yet: nobody's pose is known
        if not now:
            return {}, lost
        order = sorted(now)
        poses = marker_poses(self.h_, np.array([now[r] for r in order]))
        return {r: (float(p[0]), float(p[1]), float(p[2])) for r, p in zip(order, poses, strict=True)}, lost

    def _detect(self, gray: np.ndarray) -> dict[int, np.ndarray]:
        """The robots' marker corners found in ``gray`` (and the homography, when all four corners show)."""
        corners, ids, _ = self.detector_.detectMarkers(gray)
        if ids is None:
            return {}
        ids = ids.ravel()
        corners = np.concatenate(corners).reshape(-1, 4, 2)
        self._update_homography(ids, corners)
        return {int(i): c.astype(float) for i, c in zip(ids, corners, strict=True) if int(i) in self.missed_}

    def report(self) -> dict:
        """Frames, detections, tracks and lost robot-frames so far."""
        return dict(self.stats_)


# ----------------------------------------------------------------------------- synthetic frames


@dataclass(frozen=True)
class CameraView:
    """A synthetic overhead camera: image size [px], the arena [m], where its corners land in the image [px].

    ``corners_px`` maps the arena corners (origin, +x, +x+y, +y) to image
    points, which sets the perspective; :meth:`overhead` makes a view that
    fills the image with a slight keystone.
    """

    width: int
    height: int
    arena: tuple[float, float]
    corners_px: tuple[tuple[float, float], ...]

    @classmethod
    def overhead(cls, arena_w: float, arena_h: float, width: int = 1280, height: int = 720,
                 margin: float = 20.0, keystone: float = 0.04) -> CameraView:
        """The arena filling ``width`` × ``height`` (aspect kept), its far edge ``keystone`` narrower."""
        scale = min((width - 2 * margin) / arena_w, (height - 2 * margin) / arena_h)
        w, h = arena_w * scale, arena_h * scale
        x0, y0 = (width - w) / 2, (height - h) / 2
        k = keystone * w
        # image y grows downward: the arena's origin corner is bottom-left
        return cls(width, height, (arena_w, arena_h),
                   ((x0, y0 + h), (x0 + w, y0 + h), (x0 + w - k, y0), (x0 + k, y0)))

    def arena_to_image(self) -> np.ndarray:
        aw, ah = self.arena
        return arena_homography(np.array([[0, 0], [aw, 0], [aw, ah], [0, ah]], float),
                                np.asarray(self.corners_px, float))


def _marker_square(centre, heading: float, side: float) -> np.ndarray:
    """The marker's corners in the arena [m], OpenCV's order (top-left, top-right, bottom-right, bottom-left),
    its top edge toward ``heading``."""
    f = np.array([math.cos(heading), math.sin(heading)])  # toward the top edge
    r = np.array([f[1], -f[0]])  # the marker's right
    c, s = np.asarray(centre, float), side / 2
    return np.array([c + s * f - s * r, c + s * f + s * r, c - s * f + s * r, c - s * f - s * r])


def render_frame(view: CameraView, poses: dict[int, tuple[float, float, float]], markers: ArenaMarkers, *,
                 marker_side: float, corner_side: float | None = None, body_radius: float | None = None,
                 occluded=(), blur: float = 0.8, noise: float = 3.0, rng: np.random.Generator | None = None
                 ) -> np.ndarray:
    """A grey overhead frame ``(H, W)`` uint8 of robots at ``poses`` (``{id: (x, y, heading)}`` [m, m, rad]).

    Each robot is a dark disc (``body_radius``) carrying its ArUco marker
    (``marker_side``); the four corner markers sit at ``markers``. The
    arena plane is warped into the image by the view's perspective, then
    blurred (Gaussian, ``blur`` px) and given Gaussian noise (``noise``
    grey levels). Robots in ``occluded`` are drawn without their marker (a
    hand or a cable over it).
    """
    cv2, dictionary, _ = _aruco()
    rng = np.random.default_rng(0) if rng is None else rng
    h_img = view.arena_to_image()
    img = np.full((view.height, view.width), 200, np.uint8)
    aw, ah = view.arena
    floor = apply_homography(h_img, np.array([[0, 0], [aw, 0], [aw, ah], [0, ah]], float))
    cv2.fillPoly(img, [np.round(floor).astype(np.int32)], 170)
    corner_side = marker_side * 1.5 if corner_side is None else corner_side
    for mid, centre in zip(CORNER_IDS, markers.centres, strict=True):
        _draw_marker(cv2, dictionary, img, h_img, mid, _marker_square(centre, math.pi / 2, corner_side))
    for rid, (x, y, th) in poses.items():
        if body_radius:
            ring = apply_homography(h_img, np.c_[x + body_radius * np.cos(np.linspace(0, 2 * np.pi, 40)),
                                         y + body_radius * np.sin(np.linspace(0, 2 * np.pi, 40))])
            cv2.fillPoly(img, [np.round(ring).astype(np.int32)], 60)
        if rid not in occluded:
            _draw_marker(cv2, dictionary, img, h_img, rid, _marker_square((x, y), th, marker_side))
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise > 0:
        img = add_grain(cv2, img, noise, rng)
    return img


#: Levels of the sensor-noise table: a uniform byte picks one of this many Gaussian quantiles.
GRAIN_LEVELS = 256


def add_grain(cv2, img: np.ndarray, sd: float, rng: np.random.Generator) -> np.ndarray:
    """``img`` (uint8) plus Gaussian noise of ``sd`` grey levels, saturated to 0..255.

    Each pixel's noise is the Gaussian quantile picked by one uniform random
    byte (:data:`GRAIN_LEVELS` levels, out to ±2.9 sd): a byte per pixel and
    two table lookups cost a quarter of drawing a normal variate per pixel.
    """
    from statistics import NormalDist

    q = np.array([NormalDist().inv_cdf((k + 0.5) / GRAIN_LEVELS) for k in range(GRAIN_LEVELS)])
    v = np.round(sd * q)
    up, down = (np.clip(w, 0, 255).astype(np.uint8) for w in (v, -v))
    u = rng.integers(0, GRAIN_LEVELS, img.shape, dtype=np.uint8)
    return cv2.subtract(cv2.add(img, cv2.LUT(u, up)), cv2.LUT(u, down))


def _draw_marker(cv2, dictionary, img: np.ndarray, h_img: np.ndarray, marker_id: int, square: np.ndarray) -> None:
    """Warp marker ``marker_id`` (with a white margin) onto ``img`` at the arena ``square``."""
    px = 120
    tile = np.full((px, px), 255, np.uint8)
    inner = int(px * 0.8)
    off = (px - inner) // 2
    tile[off:off + inner, off:off + inner] = cv2.aruco.generateImageMarker(dictionary, marker_id, inner)
    # the tile's corners (with the margin) go to the square grown by the margin
    grow = px / inner
    c = square.mean(axis=0)
    dst = apply_homography(h_img, c + (square - c) * grow).astype(np.float32)
    src = np.array([[0, 0], [px, 0], [px, px], [0, px]], np.float32)
    # warp into the marker's bounding box only: a full-frame warp per marker costs milliseconds
    x0, y0 = np.maximum(np.floor(dst.min(axis=0)).astype(int) - 1, 0)
    x1, y1 = np.minimum(np.ceil(dst.max(axis=0)).astype(int) + 2, (img.shape[1], img.shape[0]))
    if x1 <= x0 or y1 <= y0:
        return  # outside the frame
    m = cv2.getPerspectiveTransform(src, dst - np.array([x0, y0], np.float32))
    size = (int(x1 - x0), int(y1 - y0))
    warped = cv2.warpPerspective(tile, m, size, flags=cv2.INTER_LINEAR, borderValue=0)
    mask = cv2.warpPerspective(np.full((px, px), 255, np.uint8), m, size, flags=cv2.INTER_NEAREST, borderValue=0)
    roi = img[y0:y1, x0:x1]
    roi[mask > 0] = warped[mask > 0]


class SyntheticCamera:
    """An overhead camera over a simulated arena: frames rendered from the true poses, read by the real localiser.

    ``swarmshape fleet world --camera synthetic``: each camera frame is
    :func:`render_frame` of the robots' true poses through the view's
    perspective, blur and noise, and the poses the fleet receives are what
    :class:`Localiser` finds in it — detection, homography and LK tracking
    with their own errors and losses, instead of Gaussian noise on the truth.

    Parameters
    ----------
    robots
        Robot ids (their markers' ids).
    arena
        The arena's width and height [m] (origin at a corner).
    marker_side, body_radius
        The robots' markers' side and bodies' radius [m].
    corner_inset, detect_every, lost_after
        As the fleet file's camera entry.
    width, height
        The image [px].
    blur, noise
        Gaussian blur [px] and sensor noise [grey levels] of each frame.
    rng
        Random generator of the noise.
    """

    def __init__(self, robots, arena: tuple[float, float], *, marker_side: float = 0.10, body_radius: float = 0.08,
                 corner_inset: float = 0.08, detect_every: int = 3, lost_after: int = 5, width: int = 1280,
                 height: int = 720, blur: float = 0.8, noise: float = 3.0, rng: np.random.Generator | None = None):
        self.robots = [int(r) for r in robots]
        self.arena = (float(arena[0]), float(arena[1]))
        self.marker_side = marker_side
        self.body_radius = body_radius
        self.corner_inset = corner_inset
        self.width = width
        self.height = height
        self.blur = blur
        self.noise = noise
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.view_ = CameraView.overhead(*self.arena, width=width, height=height)
        self.markers_ = ArenaMarkers.inset(*self.arena, corner_inset)
        self.localiser_ = Localiser(self.robots, self.markers_, lost_after=lost_after, detect_every=detect_every,
                                    marker_side=marker_side)

    def frame(self, poses: dict[int, tuple[float, float, float]]) -> np.ndarray:
        """The frame the camera takes of robots at ``poses`` [m, m, rad]."""
        return render_frame(self.view_, poses, self.markers_, marker_side=self.marker_side,
                            body_radius=self.body_radius, blur=self.blur, noise=self.noise, rng=self.rng)

    def locate(self, poses: dict[int, tuple[float, float, float]]) -> tuple[dict[int, tuple[float, float, float]],
                                                                          list[int]]:
        """What the localiser reads from the frame of ``poses``: the located robots' poses and the lost ones."""
        return self.localiser_.locate(self.frame(poses))

    def report(self) -> dict:
        """The localiser's frames, detections, tracks and lost robot-frames."""
        return self.localiser_.report()


def to_image(view: CameraView, points: np.ndarray) -> np.ndarray:
    """Arena points [m] to the view's image pixels."""
    return apply_homography(view.arena_to_image(), points)


# ----------------------------------------------------------------------------- printable markers

#: Print resolution of :func:`marker_images` [dots per inch] and millimetres per inch.
PRINT_DPI = 300
MM_PER_INCH = 25.4
#: A printed marker's white border, as a fraction of its side (the detector needs a quiet zone around it).
PRINT_BORDER = 0.25


def marker_images(robots, *, marker_side: float, corner_side: float | None = None,
                  dpi: int = PRINT_DPI) -> dict[str, np.ndarray]:
    """Printable marker images ``{file name: uint8 image}``: one per robot id and the four corner markers.

    Each image is the marker at ``marker_side`` [m] (corners: ``corner_side``,
    default 1.5 × ``marker_side``, as :func:`render_frame` draws them) at
    ``dpi``, inside a white border of :data:`PRINT_BORDER` of its side.
    Print at 100 % scale and check the black square's side with a ruler.
    """
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
    corner_side = 1.5 * marker_side if corner_side is None else corner_side
    out = {}
    specs = [(f"robot-{int(r)}.png", int(r), marker_side) for r in robots]
    specs += [(f"corner-{k}-id{mid}.png", mid, corner_side) for k, mid in enumerate(CORNER_IDS)]
    for name, mid, side in specs:
        px = max(24, round(side * 1000.0 / MM_PER_INCH * dpi))
        img = cv2.aruco.generateImageMarker(dictionary, mid, px)
        pad = round(px * PRINT_BORDER)
        out[name] = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    return out


# ----------------------------------------------------------------------------- frame sources


def frames_from(source: str):
    """Frames from a camera device (``0``, ``/dev/video0``), a video file or a folder of images (sorted by name).

    Yields ``(t, frame)`` with ``t`` the frame's time [s] (the clock for a
    device, the frame index over the file's rate for a video, the index for
    a folder). Raises ``ValueError`` naming the source when nothing opens.
    """
    import cv2

    path = Path(source)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp"))
        if not files:
            raise ValueError(f"{source}: no images (.png, .jpg, .bmp) in the folder")
        for k, p in enumerate(files):
            frame = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            if frame is None:
                raise ValueError(f"{p}: not an image OpenCV can read")
            yield float(k), frame
        return
    device = int(source) if source.isdigit() else source
    cap = cv2.VideoCapture(device)
    if not cap.isOpened():
        raise ValueError(f"{source}: no camera device or video file OpenCV can open")
    rate = cap.get(cv2.CAP_PROP_FPS) or 0.0
    live = isinstance(device, int) or str(source).startswith("/dev/")
    k = 0
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            t = time.monotonic() if live else (k / rate if rate > 0 else float(k))
            yield t, frame
            k += 1
    finally:
        cap.release()
