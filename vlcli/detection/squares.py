"""Seed 001's nested-squares pattern: Otsu threshold, contours, polygon approximation, convex
quadrilaterals clustered by centre; the cluster holding most of a pattern's squares (checked by
their area ratios and colours) is the pattern, and its orientation cue fixes the yaw.

A quadrilateral's centre is where its diagonals cross: the image of a square's centre under
any perspective, so the squares of one pattern share it exactly, however the camera is tilted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.detection.aruco import to_gray
from vlcli.detection.edges import MAX_REACH_PX, refine_quads
from vlcli.errors import InputError
from vlcli.geometry import diagonal_crossing
from vlcli.pad import NestedSquares, Pad
from vlcli.types import Detection

_MIN_AREA_PX = 30.0  # smaller quadrilaterals are noise
_MIN_LEVELS = 3  # nested squares of the right ratios and colours that make a pattern
_APPROX_RATE = 0.04  # approxPolyDP tolerance, a fraction of the contour's perimeter
_SIZE_TOLERANCE = math.log(1.25)  # a square's edge may differ this much from the expected
_CENTRE_TOLERANCE = 0.06  # of the smaller square's edge, plus _CENTRE_TOLERANCE_PX
_CENTRE_TOLERANCE_PX = 1.5
# Share of the clear space around a square's edge that its sub-pixel edge search may cover.
_WINDOW_SHARE = 0.7
_MIN_REACH_PX = 1.5  # the edge search's reach, at least (at most edges.MAX_REACH_PX)
_BORDER_PX = 2  # a quadrilateral this near the image's edge is cut off by it

_UNIT_SQUARE = np.array([[-0.5, 0.5], [0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]])  # TL TR BR BL


@dataclass(frozen=True)
class _Quad:
    corners_px: np.ndarray  # (4, 2), clockwise on screen
    area_px: float
    centre_px: np.ndarray
    dark: bool  # the outline of a black square (else of a white one)

    @property
    def edge_px(self) -> float:
        return math.sqrt(self.area_px)


@dataclass(frozen=True)
class _Pattern:
    index: int
    squares: NestedSquares
    cue_local: np.ndarray | None  # cue centre in the pattern's own frame (metres)
    cue_white: bool
    window_share: np.ndarray  # per level: sub-pixel half-window as a share of the edge

    def to_pad(self, local_m: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.squares.rotation_rad), math.sin(self.squares.rotation_rad)
        xy = local_m @ np.array([[c, -s], [s, c]]).T + np.asarray(self.squares.center_m)
        return np.column_stack([xy, np.zeros(len(xy))])


class SquaresPadDetector:
    """The nested-squares patterns of one pad."""

    def __init__(self, pad: Pad, camera=None) -> None:
        if not pad.nested_squares:
            raise InputError(f"pad {pad.name!r} has no nested-squares pattern for the squares "
                             "detector (try --detector aruco)")
        self.pad = pad
        self._patterns = [_pattern(i, p, pad) for i, p in enumerate(pad.nested_squares)]

    def detect(self, image: np.ndarray) -> list[Detection]:
        import cv2

        gray = to_gray(image)
        _, dark = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
        quads = _quadrilaterals(dark)
        clusters = _clusters(quads)
        out = []
        for pattern in self._patterns:
            best = None
            for cluster in clusters:
                levels = _match_levels(cluster, pattern.squares)
                if len(levels) >= _MIN_LEVELS and (best is None or len(levels) > len(best)):
                    best = levels
            if best is None:
                continue
            detection = _orient(gray, dark, best, pattern)
            if detection is not None:
                out.append(detection)
        return out


def _pattern(index: int, squares: NestedSquares, pad: Pad) -> _Pattern:
    """Precompute what ``detect`` needs: the cue in the pattern's frame and corner windows."""
    c, s = math.cos(squares.rotation_rad), math.sin(squares.rotation_rad)
    to_local = np.array([[c, s], [-s, c]])
    cue_local, cue_white, cue_box = None, False, None
    if squares.cue is not None:
        cue_local = to_local @ (np.asarray(squares.cue.center_m) - np.asarray(squares.center_m))
        cue_white = squares.cue.color == "white"
        half = squares.cue.size_m / 2  # the cue is drawn in the pattern's own orientation
        cue_box = (cue_local - half, cue_local + half)
    sizes = squares.sizes_m
    xmin, ymin, xmax, ymax = pad.bounds_m
    cx, cy = squares.center_m
    sheet = min(cx - xmin, xmax - cx, cy - ymin, ymax - cy) - sizes[0] / 2
    share = []
    for k, size in enumerate(sizes):
        clear = [size / 2 - sizes[k + 1] / 2] if k + 1 < len(sizes) else [size / 2]
        clear.append(sizes[k - 1] / 2 - size / 2 if k > 0 else max(sheet, 0.0))
        if cue_box is not None:
            for corner in _UNIT_SQUARE * size:
                lo, hi = cue_box
                gap = np.maximum(np.maximum(lo - corner, corner - hi), 0.0)
                clear.append(float(gap.max()))
        share.append(_WINDOW_SHARE * min(clear) / size)
    return _Pattern(index, squares, cue_local, cue_white, np.array(share))


def _quadrilaterals(dark: np.ndarray) -> list[_Quad]:
    import cv2

    contours, hierarchy = cv2.findContours(dark, cv2.RETR_TREE, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return []
    parents = hierarchy[0][:, 3]
    h, w = dark.shape
    quads = []
    for i, contour in enumerate(contours):
        if len(contour) < 4 or cv2.contourArea(contour) < _MIN_AREA_PX:
            continue
        poly = cv2.approxPolyDP(contour, _APPROX_RATE * cv2.arcLength(contour, True), True)
        if len(poly) != 4 or not cv2.isContourConvex(poly):
            continue
        corners = poly.reshape(4, 2).astype(np.float64)
        if corners.min() < _BORDER_PX or corners[:, 0].max() > w - 1 - _BORDER_PX \
                or corners[:, 1].max() > h - 1 - _BORDER_PX:
            continue
        area2 = _shoelace(corners)
        if area2 < 0:  # make the order clockwise on screen (image y points down)
            corners, area2 = corners[::-1].copy(), -area2
        depth, p = 0, parents[i]
        while p >= 0:
            depth, p = depth + 1, parents[p]
        quads.append(_Quad(corners, area2 / 2, diagonal_crossing(corners), depth % 2 == 0))
    return quads


def _shoelace(p: np.ndarray) -> float:
    q = np.roll(p, -1, axis=0)
    return float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))


def _clusters(quads: list[_Quad]) -> list[list[_Quad]]:
    """Quadrilaterals sharing a centre, each cluster largest first."""
    clusters: list[list[_Quad]] = []
    for quad in sorted(quads, key=lambda q: -q.area_px):
        tolerance = _CENTRE_TOLERANCE * quad.edge_px + _CENTRE_TOLERANCE_PX
        for cluster in clusters:
            if np.linalg.norm(cluster[0].centre_px - quad.centre_px) < tolerance:
                cluster.append(quad)
                break
        else:
            clusters.append([quad])
    return clusters


def _match_levels(cluster: list[_Quad], squares: NestedSquares) -> dict[int, _Quad]:
    """The pattern level (0 = outermost) of each square in ``cluster`` it can explain: the
    scale that explains most squares by edge ratio and colour (others, e.g. the sheet's own
    outline, are left out)."""
    sizes = np.asarray(squares.sizes_m)
    edges = np.array([q.edge_px for q in cluster])
    best: dict[int, _Quad] = {}
    for ref in cluster:
        for top in range(len(sizes)):
            if ref.dark != (top % 2 == 0):
                continue
            error = np.abs(np.log(edges[:, None] / (ref.edge_px / sizes[top]) / sizes[None, :]))
            levels: dict[int, _Quad] = {}
            for quad, row in zip(cluster, error):
                level = int(np.argmin(row))
                if row[level] < _SIZE_TOLERANCE and level not in levels \
                        and quad.dark == (level % 2 == 0):
                    levels[level] = quad
            if len(levels) > len(best):
                best = levels
    return best


def _orient(gray: np.ndarray, dark: np.ndarray, levels: dict[int, _Quad],
            pattern: _Pattern) -> Detection | None:
    """Pair every corner with its pad point, the rotation chosen by the cue."""
    import cv2

    top = min(levels)
    sizes = pattern.squares.sizes_m
    outer = levels[top].corners_px
    local_outer = (_UNIT_SQUARE * sizes[top]).astype(np.float32)
    homographies = [cv2.getPerspectiveTransform(local_outer,
                                                np.roll(outer, -r, axis=0).astype(np.float32))
                    for r in range(4)]
    if pattern.cue_local is not None:
        readings = [_reads_cue(dark, H, pattern) for H in homographies]
        if readings.count(True) != 1:
            return None  # the cue is unreadable: yaw would be ambiguous by 90 degrees
        rotation = readings.index(True)
    else:  # no cue: the quarter turn that puts the pattern's top-left corner top left
        offsets = outer - levels[top].centre_px
        rotation = int(np.argmax(offsets @ np.array([-1.0, -1.0])
                                 / np.linalg.norm(offsets, axis=1)))
    H = homographies[rotation]
    order = sorted(levels)
    quads, pad_points = [], []
    for level in order:
        local = _UNIT_SQUARE * sizes[level]
        expected = cv2.perspectiveTransform(local[None].astype(np.float32), H)[0]
        corners = levels[level].corners_px
        shift = int(np.argmin(np.linalg.norm(corners - expected[0], axis=1)))
        quads.append(np.roll(corners, -shift, axis=0))
        pad_points.append(pattern.to_pad(local))
    # One sub-pixel pass for all squares (vlcli.detection.edges), each edge search kept within
    # a share of the clear space around that square.
    reach = np.clip([pattern.window_share[k] * levels[k].edge_px for k in order],
                    _MIN_REACH_PX, MAX_REACH_PX)
    refined = refine_quads(gray, np.array(quads), np.array([levels[k].dark for k in order]),
                           reach)
    return Detection(marker_id=pattern.index, corners_px=refined.reshape(-1, 2),
                     points_pad_m=np.vstack(pad_points), size_m=float(sizes[top]),
                     kind="squares", dictionary=None)


def _reads_cue(dark: np.ndarray, H: np.ndarray, pattern: _Pattern) -> bool:
    """Whether the cue's colour is where this corner pairing puts the cue (5 points, majority)."""
    import cv2

    half = pattern.squares.cue.size_m / 4
    probe = pattern.cue_local + np.array([[0, 0], [-half, -half], [half, -half], [half, half],
                                          [-half, half]])
    px = cv2.perspectiveTransform(probe[None].astype(np.float32), H)[0]
    h, w = dark.shape
    uv = np.round(px).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    if inside.sum() < 3:
        return False
    white = dark[uv[inside, 1], uv[inside, 0]] == 0
    votes = int(white.sum()) if pattern.cue_white else int((~white).sum())
    return votes * 2 > int(inside.sum())
