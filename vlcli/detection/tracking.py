"""Tracking: where to look for the pad in the next frame, from the frames before.

Between two frames at camera rate the pad moves a few pixels, so searching the whole image
every frame is mostly waste. :class:`Tracker` predicts each marker's corners in the next frame
(where it was, turned by the camera's rotation between the frames when the vehicle's attitude
is known, plus the image motion that rotation did not explain in the frame before), and every
other marker of the pad through the homography of the largest one predicted (a nested marker
coming into view, a marker entering the image). The detector searches boxes around them
(:class:`vlcli.types.DetectionHint`): just around a marker whose image motion was measured, at
full resolution; wider, and large markers on a downscaled image, around one found in one frame
only or predicted through the homography.

The whole image is searched instead:

- on the first frame, every ``full_every`` frames (a marker appearing where nothing was
  predicted, a second pad, is found by then), after a gap in the frames, and when the last
  prediction was unsure (a marker found farther from where it was predicted than a fraction of
  the margin);
- at once, in the same frame, when the regions gave nothing (a lost pad), or when a marker found
  in the frame before and predicted wholly in view was not found.

Pure: detections and attitudes in, hints out; the caller runs the detector
(:meth:`vlcli.pipeline.pipeline.Pipeline.measure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.types import Detection, DetectionHint

FULL_EVERY = 15  # frames: half a second at 30 Hz
MAX_GAP_S = 0.25  # a longer gap between frames: the motion model no longer holds
MARGIN_PX = 12.0  # around each predicted marker (OpenCV's threshold windows reach 6 px)
# plus, for a marker found in one frame only (its motion not measured yet), this much of its
# edge and of the predicted motion (it may change that much)
MARGIN_EDGE = 0.25
MARGIN_MOTION = 1.0
# and for one whose motion was measured (predicted within 5 px through bench/tracking.py's
# descents, against 17 px without): a box just around it, searched at full resolution, gives
# the whole image's corners for less than a larger box searched downscaled. Its edge's share
# holds its quiet zone and what lies next to it: a sheet's edge cut by the box changes the
# candidates OpenCV keeps (a pasted marker 8 px inside its tile was missed in a box 10-16 px
# around it: tests/detection/test_tracking.py's scenes)
TIGHT_EDGE = 0.15
TIGHT_MOTION = 0.1
UNSURE = 0.5  # a marker found farther than this part of its margin from its prediction
BORDER_PX = 4.0  # a marker predicted this close to the image's edge may have left it
# A region is searched at 1/2 while its markers stay this wide there: smaller ones are found
# as well, but the corners found downscaled cost a refinement pass more (bench/tracking.py).
DOWNSCALED_EDGE_PX = 120.0
MAX_SCALE = 2  # at 1/4, OpenCV's corners may lie beyond the refinement's reach
# An outer marker is looked for in a crop of its own around its nested marker's prediction of
# it (vlcli.detection.aruco), down to 1/4 while it stays this wide there (the detector never
# goes below: OpenCV's sub-pixel corners of a smaller one may be pixels off at full resolution).
OUTER_EDGE_PX = 60.0
OUTER_MAX_SCALE = 4
_EYE = np.eye(3)


@dataclass
class _Track:
    corners_px: np.ndarray  # (4, 2) where it was last found
    velocity_pxps: np.ndarray  # (4, 2) image motion not explained by the camera's rotation
    moving: bool = False  # the velocity measured (found in the frame before too)


class Tracker:
    """Hints for one image sequence. ``camera`` (optional) takes the lens out of the rotation
    prediction; ``min_edge_px`` is the smallest marker the detector finds (smaller predicted
    markers are not expected)."""

    def __init__(self, pad, camera=None, *, full_every: int = FULL_EVERY,
                 min_edge_px: float = 8.0) -> None:
        self.pad = pad
        self.camera = camera
        self.full_every = max(1, int(full_every))
        self.min_edge_px = float(min_edge_px)
        self._points = {(m.dictionary, m.id): m.corners_pad_m()[:, :2] for m in pad.markers}
        self._points32 = {k: v.astype(np.float32) for k, v in self._points.items()}
        self._outer = {(m.dictionary, m.nested_in) for m in pad.markers
                       if m.nested_in is not None}
        self._keys = list(self._points)
        self._points = {k: v.tolist() for k, v in self._points.items()}
        self.reset()

    def reset(self) -> None:
        """Forget the sequence: the next frame is searched whole."""
        self._tracks: dict[tuple, _Track] = {}
        self._since_full = 0
        self._t_s: float | None = None
        self._R_ned_cam: np.ndarray | None = None
        self._unsure = True
        self._turn_cache = None
        self._expected: list[tuple] = []
        # per marker found in the frame before: its predicted corners (4, 2) and margin (px)
        self.predicted: dict[tuple, tuple[np.ndarray, float]] = {}
        self.full_searches = 0
        self.reason = "first frame"

    def hint(self, t_s: float, size_px: tuple[int, int],
             R_ned_cam: np.ndarray | None = None) -> DetectionHint | None:
        """Where to look in the frame captured at ``t_s`` (``size_px`` its (width, height),
        ``R_ned_cam`` the camera's attitude then, if known); None: search the whole image
        (:attr:`reason` says why)."""
        self._expected = []
        if not self._tracks:
            return self._full("no marker in the frame before")
        if self._since_full + 1 >= self.full_every:
            return self._full(f"every {self.full_every} frames")
        dt = t_s - self._t_s
        if not 0 < dt <= MAX_GAP_S:
            return self._full("a gap between frames")
        if self._unsure:
            return self._full("the last prediction was unsure")
        turned = self._turned(t_s, R_ned_cam)
        w, h = size_px
        # plain Python over the few markers: right after the detector ran, each NumPy call
        # costs more than its few numbers
        keys = list(self._tracks)
        tracks = [self._tracks[k] for k in keys]
        ahead = np.array([turned[k] for k in keys]) \
            + np.array([t.velocity_pxps for t in tracks]) * dt
        if not np.isfinite(ahead).all():
            return self._full("no prediction")
        quads = ahead.tolist()
        # each track's predicted motion: its largest corner coordinate's change
        motions = np.abs(ahead - np.array([t.corners_px for t in tracks])).max(axis=(1, 2))
        regions, scales, tracked, expected, predicted = [], [], [], [], {}
        outlines: list = []
        largest, largest_edge = 0, -1.0
        for key, track, q, a, motion in zip(keys, tracks, quads, ahead, motions.tolist()):
            edge = _edge(q)
            if track.moving:
                margin = MARGIN_PX + TIGHT_EDGE * edge + TIGHT_MOTION * motion
                scale = 1
            else:
                margin = MARGIN_PX + MARGIN_EDGE * edge + MARGIN_MOTION * motion
                scale = downscale_for(edge, OUTER_EDGE_PX, OUTER_MAX_SCALE) \
                    if key in self._outer else downscale_for(edge)
            if _inside(q, w, h, BORDER_PX) and edge >= 1.5 * self.min_edge_px:
                expected.append(key)
            predicted[key] = (a, margin)
            regions.append(_box(q, margin))
            scales.append(scale)
            tracked.append(key)
            outlines.append(tuple(map(tuple, q)))
            if edge > largest_edge:
                largest, largest_edge = len(tracked) - 1, edge
        self._expected = expected
        self.predicted = predicted
        if len(keys) < len(self._keys):
            # every other marker of the pad, through the largest one's homography
            H = self._homography(keys[largest], quads[largest])
            x, y = self._points[keys[largest]][0]
            front = math.copysign(1.0, H[2][0] * x + H[2][1] * y + H[2][2])
            for key in self._keys:
                if key in predicted:
                    continue
                q = _mapped(H, self._points[key], front)
                if q is None:
                    continue
                edge = _edge(q)
                if edge >= self.min_edge_px and _inside(q, w, h, 0.0):
                    regions.append(_box(q, MARGIN_PX + MARGIN_EDGE * edge))
                    scales.append(downscale_for(edge))
                    tracked.append(None)
        self.reason = "tracking"
        outlines += [None] * (len(tracked) - len(outlines))
        return DetectionHint(tuple(regions), tuple(scales), tuple(tracked), tuple(outlines))

    def search_whole(self, detections: list[Detection]) -> bool:
        """Whether what the regions gave calls for searching the whole image now: nothing (a
        lost pad), or a marker found in the frame before and predicted wholly in view missing."""
        got = {(d.dictionary, d.marker_id) for d in detections}
        missing = [k for k in self._expected if k not in got]
        if detections and not missing:
            return False
        self._full("nothing in the regions" if not detections else "expected markers not found")
        return True

    def update(self, detections: list[Detection], t_s: float, full: bool,
               R_ned_cam: np.ndarray | None = None) -> None:
        """What the detector found in the frame at ``t_s`` (``full``: over the whole image)."""
        if full:
            self._since_full = 0
        else:
            self._since_full += 1
        dt = None if self._t_s is None else t_s - self._t_s
        turned = self._turned(t_s, R_ned_cam)
        unsure = False
        tracks = {}
        for d in detections:
            key = (d.dictionary, d.marker_id)
            if key not in self._points:
                continue
            corners = np.asarray(d.corners_px[:4], dtype=np.float64)
            old = self._tracks.get(key)
            velocity, moving = np.zeros((4, 2)), False
            if old is not None and dt is not None and 0 < dt <= MAX_GAP_S:
                velocity, moving = (corners - turned[key]) / dt, True
                guess = self.predicted.get(key)
                if not full and guess is not None:
                    unsure |= float(np.abs(corners - guess[0]).max()) > UNSURE * guess[1]
            tracks[key] = _Track(corners, velocity, moving)
        self._tracks = tracks
        self._t_s = t_s
        self._R_ned_cam = None if R_ned_cam is None else np.asarray(R_ned_cam, dtype=float)
        self._unsure = unsure
        self.predicted = {}
        self._turn_cache = None

    def _full(self, reason: str) -> None:
        self.reason = reason
        self.full_searches += 1
        return None

    def _turned(self, t_s: float, R_ned_cam) -> dict:
        """Each track's corners moved as the camera's rotation since the frame before moves
        them (unmoved without both attitudes), all in one pass; kept for the frame's update."""
        if self._turn_cache is not None and self._turn_cache[0] == t_s:
            return self._turn_cache[1]
        turned = {k: t.corners_px for k, t in self._tracks.items()}
        if R_ned_cam is not None and self._R_ned_cam is not None and self.camera is not None \
                and turned:
            R = np.asarray(R_ned_cam, dtype=float).T @ self._R_ned_cam  # old -> new camera
            # (np.allclose costs more than the turn itself right after the detector ran)
            turn = float(np.abs(R - _EYE).max())
            if math.isfinite(turn) and turn > 1e-9:
                px = np.concatenate(list(turned.values()))
                rays = np.ones((len(px), 3))
                rays[:, :2] = self.camera.undistort_points(px)
                rays = rays @ R.T
                if (rays[:, 2] > 1e-6).all():
                    moved = self.camera.project(rays).reshape(-1, 4, 2)
                    turned = dict(zip(turned, moved))
        self._turn_cache = (t_s, turned)
        return turned

    def _homography(self, key, corners: list) -> list:
        """Pad plane -> pixels (3x3, lists), from marker ``key``'s predicted ``corners``."""
        import cv2

        return cv2.getPerspectiveTransform(self._points32[key],
                                           np.array(corners, dtype=np.float32)).tolist()


def downscale_for(edge_px: float, min_edge_px: float = DOWNSCALED_EDGE_PX,
                  max_scale: int = MAX_SCALE) -> int:
    """How many times (1, 2, 4, ..., ``max_scale`` at most) a region whose smallest marker is
    ``edge_px`` wide may be downscaled: the marker stays ``min_edge_px`` wide or more."""
    scale = 1
    while scale < max_scale and edge_px / (2 * scale) >= min_edge_px:
        scale *= 2
    return scale


def _edge(q: list) -> float:
    """The size of a quadrilateral (four [x, y]): the root of its area."""
    ax, ay = q[2][0] - q[0][0], q[2][1] - q[0][1]
    bx, by = q[3][0] - q[1][0], q[3][1] - q[1][1]
    return math.sqrt(abs(ax * by - ay * bx) / 2)


def _inside(q: list, w: int, h: int, border_px: float) -> bool:
    """Whether a quadrilateral lies wholly ``border_px`` or more inside a w x h image."""
    return all(border_px <= x <= w - 1 - border_px and border_px <= y <= h - 1 - border_px
               for x, y in q)


def _box(q: list, margin_px: float) -> tuple[int, int, int, int]:
    """The pixel box (x0, y0, x1, y1; x1, y1 exclusive) ``margin_px`` around a quadrilateral."""
    xs, ys = [c[0] for c in q], [c[1] for c in q]
    return (math.floor(min(xs) - margin_px), math.floor(min(ys) - margin_px),
            math.ceil(max(xs) + margin_px) + 1, math.ceil(max(ys) + margin_px) + 1)


def _mapped(H: list, points: list, front: float) -> list | None:
    """``points`` ([x, y] on the pad) through the homography ``H``; None if one is not in
    front (its homogeneous scale not of the sign ``front`` that points in front have)."""
    out = []
    for x, y in points:
        z = H[2][0] * x + H[2][1] * y + H[2][2]
        if not z * front > 1e-12:
            return None
        out.append([(H[0][0] * x + H[0][1] * y + H[0][2]) / z,
                    (H[1][0] * x + H[1][1] * y + H[1][2]) / z])
    return out if all(math.isfinite(v) for c in out for v in c) else None


def takes_hint(detector) -> bool:
    """Whether ``detector.detect`` accepts a ``hint`` keyword (a :class:`DetectionHint`)."""
    import inspect

    try:
        return "hint" in inspect.signature(detector.detect).parameters
    except (AttributeError, TypeError, ValueError):
        return False
