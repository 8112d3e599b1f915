"""The camera model's rays, inverted exactly and cached per camera.

The renderer needs the exact inverse of :meth:`CameraModel.project` (its ground truth) for
millions of sub-pixel rays per frame. A grid of pixel-corner rays is inverted by OpenCV to
full convergence once per camera; rays in between are interpolated from it and polished by
Newton steps on the forward model (:func:`distort`: OpenCV's formulas in numpy, checked
against OpenCV in tests), to ~1e-7 px.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from vlcli.camera import FISHEYE, CameraModel

_CRITERIA = (3, 200, 1e-15)  # cv2.TERM_CRITERIA_COUNT | EPS, iterations, epsilon
# The visible frustum is padded by this many pixels so clipped polygon edges fall off-image.
MARGIN_PX = 4.0


def normalized(camera: CameraModel, pixels: np.ndarray) -> np.ndarray:
    """Distorted pixels (N, 2) to normalised image coordinates (N, 2), the exact inverse of
    ``camera.project`` on (x, y, 1)."""
    import cv2

    pts = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
    if not any(camera.distortion):
        return (pts.reshape(-1, 2) - [camera.cx, camera.cy]) / [camera.fx, camera.fy]
    if camera.model == FISHEYE:
        out = cv2.fisheye.undistortPoints(pts, camera.K, camera.D, criteria=_CRITERIA)
    else:
        out = cv2.undistortPoints(pts, camera.K, camera.D, None, None, None, _CRITERIA)
    return out.reshape(-1, 2)


def distort(camera: CameraModel, xy: np.ndarray) -> np.ndarray:
    """Normalised coordinates (N, 2) to pixels (N, 2): ``camera.project`` of (x, y, 1)."""
    x, y = xy[:, 0], xy[:, 1]
    d = camera.D
    if camera.model == FISHEYE:
        r = np.hypot(x, y)
        theta = np.arctan(r)
        t2 = theta * theta
        theta_d = theta * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(r > 1e-12, theta_d / r, 1.0)
        xd, yd = x * scale, y * scale
    elif len(d) > 12 and any(d[12:]):  # tilted sensor: leave it to OpenCV
        return camera.project(np.column_stack([xy, np.ones(len(xy))]))
    else:
        d = np.concatenate([d, np.zeros(12 - min(len(d), 12))])[:12]
        k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xy2 = 2 * x * y
        xd = x * radial + p1 * xy2 + p2 * (r2 + 2 * x * x) + r2 * (s1 + s2 * r2)
        yd = y * radial + p1 * (r2 + 2 * y * y) + p2 * xy2 + r2 * (s3 + s4 * r2)
    return np.column_stack([camera.fx * xd + camera.cx, camera.fy * yd + camera.cy])


@dataclass(frozen=True)
class Lens:
    """What the renderer needs to know about a camera, computed once."""

    corners_xy: np.ndarray  # (H+1, W+1, 2) normalised coordinates of pixel corners (u-0.5, v-0.5)
    box: tuple[float, float, float, float]  # normalised xmin, xmax, ymin, ymax seen (+margin)
    px_per_normalized: float  # the largest pixels per unit of normalised coordinate
    distorted: bool


@functools.lru_cache(maxsize=4)
def lens(camera: CameraModel) -> Lens:
    w, h = camera.width_px, camera.height_px
    xy = _pixel_corner_rays(camera)
    xy.setflags(write=False)

    m = MARGIN_PX
    u = np.linspace(-0.5 - m, w - 0.5 + m, 4 * w)
    v = np.linspace(-0.5 - m, h - 0.5 + m, 4 * h)
    edge = np.concatenate([np.column_stack([u, np.full_like(u, v[0])]),
                           np.column_stack([u, np.full_like(u, v[-1])]),
                           np.column_stack([np.full_like(v, u[0]), v]),
                           np.column_stack([np.full_like(v, u[-1]), v])])
    n = normalized(camera, edge)
    box = (float(n[:, 0].min()), float(n[:, 0].max()), float(n[:, 1].min()), float(n[:, 1].max()))

    # The smallest normalised step between neighbouring pixel corners bounds how many pixels
    # a unit of normalised coordinate spans anywhere in the image.
    step = min(np.hypot(*np.diff(xy, axis=1).reshape(-1, 2).T).min(),
               np.hypot(*np.diff(xy, axis=0).reshape(-1, 2).T).min())
    return Lens(xy, box, float(1.0 / step), bool(any(camera.distortion)))


_COARSE_PX = 16  # OpenCV inverts every 16th pixel corner; Newton polishes those in between
_CONVERGED_PX = 1e-10


def _pixel_corner_rays(camera: CameraModel) -> np.ndarray:
    """Normalised coordinates (H+1, W+1, 2) of every pixel corner, the exact inverse of
    ``camera.project``. Inverting a million points with OpenCV's iteration takes 10-20 s; a
    coarse grid of them, interpolated and polished by Newton steps on :func:`distort`, gives
    the same rays to 1e-10 px in a fraction of that, OpenCV taking any point Newton leaves."""
    w, h = camera.width_px, camera.height_px
    u = np.arange(w + 1) - 0.5
    v = np.arange(h + 1) - 0.5
    uu, vv = np.meshgrid(u, v)
    target = np.column_stack([uu.ravel(), vv.ravel()])
    if not any(camera.distortion):
        return normalized(camera, target).reshape(h + 1, w + 1, 2)
    cu = np.unique(np.append(u[::_COARSE_PX], u[-1]))
    cv_ = np.unique(np.append(v[::_COARSE_PX], v[-1]))
    cuu, cvv = np.meshgrid(cu, cv_)
    coarse = normalized(camera, np.column_stack([cuu.ravel(), cvv.ravel()]))
    coarse = coarse.reshape(len(cv_), len(cu), 2)
    # bilinear between the coarse rays
    i = np.minimum(np.searchsorted(cu, u, side="right") - 1, len(cu) - 2)
    j = np.minimum(np.searchsorted(cv_, v, side="right") - 1, len(cv_) - 2)
    fu = ((u - cu[i]) / (cu[i + 1] - cu[i]))[None, :, None]
    fv = ((v - cv_[j]) / (cv_[j + 1] - cv_[j]))[:, None, None]
    a, b = coarse[j][:, i], coarse[j][:, i + 1]
    c, d = coarse[j + 1][:, i], coarse[j + 1][:, i + 1]
    xy = ((a + (b - a) * fu) * (1 - fv) + (c + (d - c) * fu) * fv).reshape(-1, 2)
    step = 1e-7
    for _ in range(6):
        p = distort(camera, xy)
        err = target - p
        if np.abs(err).max() < _CONVERGED_PX:
            break
        jx = (distort(camera, xy + [step, 0.0]) - p) / step  # d(pixel)/dx
        jy = (distort(camera, xy + [0.0, step]) - p) / step  # d(pixel)/dy
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            dx = (jy[:, 1] * err[:, 0] - jy[:, 0] * err[:, 1]) / det
            dy = (jx[:, 0] * err[:, 1] - jx[:, 1] * err[:, 0]) / det
        xy = xy + np.column_stack([dx, dy])
    bad = ~(np.abs(target - distort(camera, xy)).max(axis=1) < _CONVERGED_PX)
    if bad.any():
        xy[bad] = normalized(camera, target[bad])
    return xy.reshape(h + 1, w + 1, 2)


def subpixel_normalized(camera: CameraModel, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Normalised coordinates (N, 2) of pixel positions ``u, v`` inside the image: bilinear
    between the exact pixel-corner grid, then Newton steps on :func:`distort` (the cell's
    own slope as Jacobian) until within ~1e-9 px."""
    grid = lens(camera).corners_xy
    h, w = grid.shape[0] - 1, grid.shape[1] - 1
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    gu = np.clip(u + 0.5, 0, w)
    gv = np.clip(v + 0.5, 0, h)
    i = np.minimum(gu.astype(np.int64), w - 1)
    j = np.minimum(gv.astype(np.int64), h - 1)
    fu, fv = gu - i, gv - j
    flat = j * (w + 1) + i
    out = []
    for comp in (grid[..., 0].ravel(), grid[..., 1].ravel()):
        a, b = comp[flat], comp[flat + 1]
        c, d = comp[flat + w + 1], comp[flat + w + 2]
        top, bottom = a + (b - a) * fu, c + (d - c) * fu
        out.append((top + (bottom - top) * fv, (b - a) + ((d - c) - (b - a)) * fv,
                    (c - a) + ((d - b) - (c - a)) * fu))
    (x, dx_du, dx_dv), (y, dy_du, dy_dv) = out
    if lens(camera).distorted:
        for _ in range(2):
            p = distort(camera, np.column_stack([x, y]))
            eu, ev = u - p[:, 0], v - p[:, 1]
            x = x + dx_du * eu + dx_dv * ev
            y = y + dy_du * eu + dy_dv * ev
    return np.column_stack([x, y])


@functools.lru_cache(maxsize=4)
def centre_normalized(camera: CameraModel) -> np.ndarray:
    """Normalised coordinates (H, W, 2) float32 of the pixel centres (per-pixel work at 1x)."""
    g = lens(camera).corners_xy
    out = (0.25 * (g[:-1, :-1] + g[1:, :-1] + g[:-1, 1:] + g[1:, 1:])).astype(np.float32)
    out.setflags(write=False)
    return out
