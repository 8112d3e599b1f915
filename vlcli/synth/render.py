"""Rendering a planar target by a camera model from a pose, with exact ground truth.

A pixel is the mean of ``oversample``² samples on a k x k grid (:func:`sample_offsets`); each
sample is the printed grey level where its ray through the lens model (distortion included)
meets the plane z = 0, so what a test measures against (:func:`project`) is exact by
construction. Two ways to compute the same samples:

- ``mode="exact"``: the target's outlines (:mod:`.outline`) are filled at one sample per
  pixel (:mod:`.raster`); only pixels next to an outline (the only ones whose samples can
  differ) are then sampled ``oversample``² times, each sample's ray traced to the plane and
  read from the printed shapes (:func:`vlcli.pad.drawing.sample`). Identical to tracing
  every sample (tested).
- ``mode="fast"``: the outlines are filled at ``oversample`` times the resolution and
  averaged down, each sample decided by the outline polygon through projected vertices
  rather than by its own ray: a sample within ~1e-3 px of an edge may fall the other way.

Either way an edge is placed to within 1/(2k) px (worst along a pixel row or column; edges
at other angles average out along their length). docs/performance.md has the figures.
"""

from __future__ import annotations

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.pad.drawing import sample
from vlcli.synth.lens import subpixel_normalized
from vlcli.synth.outline import project_layers
from vlcli.synth.raster import paint
from vlcli.synth.target import PlanarTarget

MODES = ("exact", "fast")
_TILE_PX = 32
_LEVELS = 257  # fast mode keeps grey levels in uint16 as value * 257 (255 -> 65535)


def render(target: PlanarTarget, camera: CameraModel, pose: CameraPose, *, oversample: int = 3,
           background: float | np.ndarray = 96.0, mode: str = "exact",
           to_camera=None) -> np.ndarray:
    """The ideal image (float32, 0-255 scale, no noise) of ``target`` seen from ``pose``.

    ``background`` is the grey level off the printed sheet: a number, or an image of the
    output size (a textured floor, see :mod:`vlcli.synth.texture`). ``to_camera`` (pad-plane
    points (N, 2) to camera-frame points (N, 3); :mod:`vlcli.synth.world`) draws a scene that
    is not the flat plane seen from one pose: fast mode only, each vertex put where it maps.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, not {mode!r}")
    if to_camera is not None and mode != "fast":
        raise ValueError("a warped scene (curl, rolling shutter) renders in mode 'fast' only")
    k = max(1, int(oversample))
    keep, outlines = project_layers(target, camera, pose, to_camera)
    colours = [target.layers[i][1] for i in keep]
    sheet = outlines[:1] if keep[:1] == [0] else []
    h, w = camera.height_px, camera.width_px
    bg = np.broadcast_to(np.asarray(background, dtype=np.float32), (h, w))
    if mode == "fast":
        return _fast(outlines, colours, sheet, k, bg, np.ndim(background) == 0)
    return _exact(target, camera, pose, outlines, colours, sheet, k, bg)


def project(points_pad: np.ndarray, camera: CameraModel, pose: CameraPose) -> np.ndarray:
    """Exact pixel positions (N, 2) of pad-frame points (N, 3): the render's ground truth."""
    return camera.project(pose.pad_to_cam(points_pad))


def _fast(outlines, colours, sheet, k, bg, uniform_bg: bool) -> np.ndarray:
    h, w = bg.shape
    fine = np.zeros((h * k, w * k), np.uint16)
    if uniform_bg:
        fine[:] = np.clip(np.rint(float(bg[0, 0]) * _LEVELS), 0, 65535)
    paint(fine, outlines, [c * _LEVELS for c in colours], scale=k)
    image = _average(fine, k) / _LEVELS
    if uniform_bg:
        return image
    coverage = np.zeros_like(fine)
    paint(coverage, sheet, [65535], scale=k)
    return image + (1.0 - _average(coverage, k) / 65535) * bg


def _average(fine: np.ndarray, k: int) -> np.ndarray:
    import cv2

    if k == 1:
        return fine.astype(np.float32)
    h, w = fine.shape[0] // k, fine.shape[1] // k
    return cv2.resize(fine, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)


def _exact(target, camera, pose, outlines, colours, sheet, k, bg) -> np.ndarray:
    h, w = bg.shape
    values = paint(np.zeros((h, w), np.uint8), outlines, colours).astype(np.float32)
    coverage = paint(np.zeros((h, w), np.uint8), sheet, [1]).astype(np.float32)
    rows, cols = _band(outlines, h, w)
    if len(rows):
        values[rows, cols], coverage[rows, cols] = _supersample(target, camera, pose, rows, cols, k)
    return values + (1.0 - coverage) * bg


def _band(outlines: list[np.ndarray], h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixels an outline may cross, grouped by tile: every point of an outline is within
    0.25 px of a mark, so a pixel it crosses is next to a marked one."""
    import cv2

    if not outlines:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a = np.concatenate(outlines)
    sizes = np.array([len(o) for o in outlines])
    ends = np.cumsum(sizes)
    nxt = np.arange(len(a)) + 1
    nxt[ends - 1] = ends - sizes
    n = np.ceil(np.hypot(*(a[nxt] - a).T) / 0.5).astype(np.int64) + 1
    e = np.repeat(np.arange(len(a)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / n[e]
    p = np.rint(a[e] + t[:, None] * (a[nxt[e]] - a[e])) + 1  # +1: a one-pixel frame
    inside = (p[:, 0] >= 0) & (p[:, 0] <= w + 1) & (p[:, 1] >= 0) & (p[:, 1] <= h + 1)
    p = p[inside].astype(np.int64)
    marks = np.zeros((h + 2, w + 2), np.uint8)
    marks[p[:, 1], p[:, 0]] = 1
    marks = cv2.dilate(marks, np.ones((3, 3), np.uint8))[1:-1, 1:-1]
    rows, cols = np.nonzero(marks)
    order = np.argsort((rows // _TILE_PX) * (w // _TILE_PX + 1) + cols // _TILE_PX, kind="stable")
    return rows[order], cols[order]


def sample_offsets(k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k² sample positions in a pixel, relative to its centre: a plain k x k grid, the
    same in both modes. (An n-rooks pattern would place edges along pixel rows and columns
    to 1/k² px, but measured no better for corners at other angles; the grid keeps the two
    modes sample for sample alike.)"""
    o = (np.arange(k) + 0.5) / k - 0.5
    return np.meshgrid(o, o)


def _supersample(target, camera, pose, rows, cols, k):
    """Mean printed grey level and sheet coverage of pixels (rows, cols), grouped by tile,
    over k² rays each."""
    ox, oy = sample_offsets(k)
    u = (cols[:, None] + ox.ravel()).ravel()
    v = (rows[:, None] + oy.ravel()).ravel()
    xy = subpixel_normalized(camera, u, v)
    R, t = pose.R_pad_cam, pose.t_pad_cam_m
    dx, dy, dz = (R[i, 0] * xy[:, 0] + R[i, 1] * xy[:, 1] + R[i, 2] for i in range(3))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -t[2] / dz
    x, y = t[0] + s * dx, t[1] + s * dy
    xmin, ymin, xmax, ymax = target.bounds_m
    on = (s > 0) & (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
    tile = (rows // _TILE_PX) * (1 << 20) + cols // _TILE_PX
    cuts = (np.nonzero(np.diff(tile))[0] + 1) * (k * k)
    grey = _sample_by_tile(target, x, y, on, cuts)
    n = len(rows)
    return grey.reshape(n, k * k).mean(axis=1), on.reshape(n, k * k).mean(axis=1)


def _sample_by_tile(target: PlanarTarget, x, y, on, cuts) -> np.ndarray:
    """:func:`sample` slice by slice (tiles), each against the few shapes near it; 0 off the
    sheet."""
    out = np.zeros(len(x), np.float32)
    bounds = target.shape_bounds_m
    shapes = target.shapes
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, len(x)]):
        m = on[a:b]
        if not m.any():
            continue
        xs, ys = x[a:b][m], y[a:b][m]
        near = np.nonzero((bounds[:, 0] <= xs.max()) & (bounds[:, 2] >= xs.min())
                          & (bounds[:, 1] <= ys.max()) & (bounds[:, 3] >= ys.min()))[0]
        out[a:b][m] = sample([shapes[i] for i in near], xs, ys)
    return out
