"""Seed 001's nested-squares pattern: Otsu threshold, contours, polygon approximation, convex
quadrilaterals clustered by centre; the cluster holding most of a pattern's squares (checked by
their area ratios and colours, any two or more of them) is the pattern, and its orientation cue
fixes the yaw when it is in view (docs/locate.md).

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
_MIN_LEVELS = 2  # nested squares of the right ratios and colours that make a pattern
# A square of _SEEN_EDGE_PX or more is found as a quadrilateral (if blur shrinks it out of its
# level's size, still as one); from _RESOLVED_EDGE_PX it shows in the thresholded image at least
# as an outline inside the square around it (smaller than both of the next two: specks) ...
_SEEN_EDGE_PX = 20.0
_SHRUNK = 0.5  # blur may shrink a small square's outline this much (measured ~0.7)
_RESOLVED_EDGE_PX = 5.0
_MIN_INNER_AREA_PX = 4.0
_MIN_INNER_SHARE = 0.02
# ... or it shows as a shade at the centre: this share of the contrast with the band around
_MIN_CENTRE_CONTRAST = 0.25
_g = np.linspace(-0.12, 0.12, 3)
_CONTRAST_PROBES = np.vstack([  # in edges of the square: its centre, its own band, the next out
    np.array(np.meshgrid(_g, _g)).reshape(2, -1).T,
    0.375 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]]),
    0.65 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])]).astype(np.float32)
del _g
_APPROX_RATE = 0.04  # approxPolyDP tolerance, a fraction of the contour's perimeter
_SIZE_TOLERANCE = math.log(1.25)  # a square's edge may differ this much from the expected
_CENTRE_TOLERANCE = 0.06  # of the smaller square's edge, plus _CENTRE_TOLERANCE_PX
_CENTRE_TOLERANCE_PX = 1.5
# Share of the clear space around a square's edge that its sub-pixel edge search may cover.
_WINDOW_SHARE = 0.7
_MIN_REACH_PX = 1.5  # the edge search's reach, at least (at most edges.MAX_REACH_PX)
_BORDER_PX = 2  # a quadrilateral this near the image's edge is cut off by it

_UNIT_SQUARE = np.array([[-0.5, 0.5], [0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]])  # TL TR BR BL
_MID_SIDES = np.array([[0.0, 0.5], [0.5, 0.0], [0.0, -0.5], [-0.5, 0.0]])


@dataclass(frozen=True)
class _Quad:
    corners_px: np.ndarray  # (4, 2), clockwise on screen
    area_px: float
    centre_px: np.ndarray
    dark: bool  # the outline of a black square (else of a white one)
    inner_area_px: float = 0.0  # the largest outline inside it (0: it holds nothing)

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
        self.camera = camera  # its lens is taken out of the corner refinement's edge fits
        self._patterns = [_pattern(i, p, pad) for i, p in enumerate(pad.nested_squares)]

    def detect(self, image: np.ndarray) -> list[Detection]:
        import cv2

        gray = to_gray(image)
        _, dark = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
        clusters = _clusters(_quadrilaterals(dark))
        out = []
        for pattern in self._patterns:
            detection = _find(gray, dark, clusters, pattern, self.camera)
            if detection is not None:
                out.append(detection)
        return out


def _find(gray: np.ndarray, dark: np.ndarray, clusters: list[list[_Quad]],
          pattern: _Pattern, camera=None) -> Detection | None:
    """The pattern from the cluster that shows most of its squares, each square paired with
    its level; None when no cluster is read one way only."""
    best: tuple[int, Detection] | None = None
    for cluster in clusters:
        readings = [levels for levels in _level_readings(cluster, pattern.squares)
                    if len(levels) >= _MIN_LEVELS
                    and _consistent(gray, dark, cluster, levels, pattern)]
        if not readings:
            continue
        n = max(len(levels) for levels in readings)
        found = [d for d in (_orient(gray, dark, levels, pattern, camera)
                             for levels in readings if len(levels) == n) if d is not None]
        if len(found) > 1:  # squares that could be several levels: the cue must tell
            found = [d for d in found if d.yaw_resolved]
        if len(found) == 1 and (best is None or n > best[0]):
            best = (n, found[0])
    return None if best is None else best[1]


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
        inner, child = 0.0, hierarchy[0][i][2]
        while child >= 0:
            inner = max(inner, cv2.contourArea(contours[child]))
            child = hierarchy[0][child][0]
        quads.append(_Quad(corners, area2 / 2, diagonal_crossing(corners), depth % 2 == 0,
                           inner))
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


def _level_readings(cluster: list[_Quad], squares: NestedSquares) -> list[dict[int, _Quad]]:
    """The ways to read the squares of ``cluster`` as levels of the pattern (0 = outermost),
    by edge ratio and colour, most squares explained first (others, e.g. the sheet's own
    outline, are left out). The pattern halves its edge at every level, so a run of squares
    fits several levels two apart: :func:`_consistent` tells them apart."""
    sizes = np.asarray(squares.sizes_m)
    edges = np.array([q.edge_px for q in cluster])
    # per reading of the largest square found (which quad, which level): the one explaining
    # most squares, then with the smallest size error
    readings: dict[tuple, tuple[int, float, dict[int, _Quad]]] = {}
    for ref in cluster:
        for top in range(len(sizes)):
            if ref.dark != (top % 2 == 0):
                continue
            error = np.abs(np.log(edges[:, None] / (ref.edge_px / sizes[top]) / sizes[None, :]))
            levels: dict[int, _Quad] = {}
            total = 0.0
            for i, row in enumerate(error):
                level = int(np.argmin(row))
                if row[level] < _SIZE_TOLERANCE and level not in levels \
                        and cluster[i].dark == (level % 2 == 0):
                    levels[level] = cluster[i]
                    total += row[level]
            if not levels:
                continue
            key = (id(levels[min(levels)]), min(levels))
            if key not in readings or (-len(levels), total) < readings[key][:2]:
                readings[key] = (-len(levels), total, levels)
    return [levels for _, _, levels in sorted(readings.values(), key=lambda r: r[:2])]


def _consistent(gray: np.ndarray, dark: np.ndarray, cluster: list[_Quad],
                levels: dict[int, _Quad], pattern: _Pattern) -> bool:
    """Whether the image around the squares agrees with reading them as ``levels``: inside the
    innermost, the next level when it is large enough to show (nothing inside the pattern's
    innermost square); around the outermost, the colour of the square around it."""
    import cv2

    sizes = pattern.squares.sizes_m
    inner = max(levels)
    q = levels[inner]
    outline_inside = q.inner_area_px >= max(_MIN_INNER_AREA_PX, _MIN_INNER_SHARE * q.area_px)
    if inner + 1 == len(sizes):
        if outline_inside:
            return False  # the pattern's innermost square holds nothing
    else:  # the next square shows inside it, as a square when large, else at least a shade
        next_edge_px = q.edge_px * sizes[inner + 1] / sizes[inner]
        if next_edge_px >= _SEEN_EDGE_PX:
            if not any(c.dark != q.dark and _SHRUNK < c.edge_px / next_edge_px < 1.0
                       for c in cluster):
                return False
        elif next_edge_px >= _RESOLVED_EDGE_PX and not outline_inside \
                and _centre_contrast(gray, q) < _MIN_CENTRE_CONTRAST:
            return False
    top = min(levels)
    if top > 0:  # halfway out to the square around it, on each side: that square's colour
        outer = levels[top]
        H = _homography(outer, sizes[top])
        band = cv2.perspectiveTransform((_MID_SIDES * (sizes[top] + sizes[top - 1]) / 2)[None]
                                        .astype(np.float32), H)[0]
        h, w = dark.shape
        seen = [_dark_at(dark, p) for p in band
                if 1 <= p[0] <= w - 2 and 1 <= p[1] <= h - 2]
        if seen and 2 * sum(d == outer.dark for d in seen) >= len(seen):
            return False
    return True


def _centre_contrast(gray: np.ndarray, quad: _Quad) -> float:
    """How far the grey level at the centre of ``quad`` (where a next level would be) departs
    from its own, as a share of the contrast with the band around it (blur may leave a small
    square only a shade, with no outline of its own)."""
    import cv2

    points = cv2.perspectiveTransform(_CONTRAST_PROBES[None], _homography(quad, 1.0))[0]
    h, w = gray.shape
    uv = np.rint(points).astype(int)
    uv[:, 0] = np.clip(uv[:, 0], 0, w - 1)
    uv[:, 1] = np.clip(uv[:, 1], 0, h - 1)
    g = gray[uv[:, 1], uv[:, 0]].astype(np.float64)
    centre, own, around = g[:9].mean(), g[9:17].mean(), g[17:].mean()
    return abs(centre - own) / max(abs(around - own), 1.0)


def _homography(quad: _Quad, size_m: float) -> np.ndarray:
    """From a square of ``size_m`` about the pattern's centre to ``quad`` (in some quarter
    turn: what it is used for does not depend on which)."""
    import cv2

    return cv2.getPerspectiveTransform((_UNIT_SQUARE * size_m).astype(np.float32),
                                       quad.corners_px.astype(np.float32))


def _dark_at(dark: np.ndarray, centre_px: np.ndarray) -> bool:
    """The colour of the 3x3 pixels around ``centre_px`` (majority)."""
    h, w = dark.shape
    u = int(np.clip(round(float(centre_px[0])), 1, w - 2))
    v = int(np.clip(round(float(centre_px[1])), 1, h - 2))
    return int(np.count_nonzero(dark[v - 1:v + 2, u - 1:u + 2])) >= 5


def _orient(gray: np.ndarray, dark: np.ndarray, levels: dict[int, _Quad],
            pattern: _Pattern, camera=None) -> Detection | None:
    """Pair every corner with its pad point, the rotation chosen by the cue."""
    import cv2

    top = min(levels)
    sizes = pattern.squares.sizes_m
    outer = levels[top].corners_px
    local_outer = (_UNIT_SQUARE * sizes[top]).astype(np.float32)
    homographies = [cv2.getPerspectiveTransform(local_outer,
                                                np.roll(outer, -r, axis=0).astype(np.float32))
                    for r in range(4)]
    yaw_resolved = True
    if pattern.cue_local is not None:
        readings = [_reads_cue(dark, H, pattern) for H in homographies]
        if readings.count(True) > 1:
            return None  # the cue seen in two places: not this pattern
        # The cue is where it reads, else in the one place out of view; with several places
        # out of view the quarter turn is unknown (close up, only inner squares in view).
        turns = [readings.index(True)] if True in readings else \
            [r for r, seen in enumerate(readings) if seen is None]
        if not turns:
            return None  # in view everywhere and nowhere seen: hidden, or not this pattern
        yaw_resolved = len(turns) == 1
    else:
        turns, yaw_resolved = [0, 1, 2, 3], False
    if len(turns) == 1:
        rotation = turns[0]
    else:  # the quarter turn that puts the pattern's top-left corner nearest the image's
        offsets = outer - levels[top].centre_px
        lean = offsets @ np.array([-1.0, -1.0]) / np.linalg.norm(offsets, axis=1)
        rotation = max(turns, key=lambda r: lean[r])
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
                           reach, camera)
    return Detection(marker_id=pattern.index, corners_px=refined.reshape(-1, 2),
                     points_pad_m=np.vstack(pad_points), size_m=float(sizes[top]),
                     kind="squares", dictionary=None, yaw_resolved=yaw_resolved)


def _reads_cue(dark: np.ndarray, H: np.ndarray, pattern: _Pattern) -> bool | None:
    """Whether the cue's colour is where this corner pairing puts the cue (5 points, majority);
    None when too little of that place is in view to tell."""
    import cv2

    half = pattern.squares.cue.size_m / 4
    probe = pattern.cue_local + np.array([[0, 0], [-half, -half], [half, -half], [half, half],
                                          [-half, half]])
    px = cv2.perspectiveTransform(probe[None].astype(np.float32), H)[0]
    h, w = dark.shape
    uv = np.round(px).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    if inside.sum() < 3:
        return None
    white = dark[uv[inside, 1], uv[inside, 0]] == 0
    votes = int(white.sum()) if pattern.cue_white else int((~white).sum())
    return votes * 2 > int(inside.sum())
