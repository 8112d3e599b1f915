"""A target's polygons and discs as the camera sees them: closed outlines in distorted pixels.

Each convex polygon is clipped in the pad plane to the part the camera can see (in front of
it and inside the frustum padded by :data:`lens.MARGIN_PX`), so every outline is finite and
any edge the clipping adds lies outside the image. A straight pad edge stays straight in
normalised image coordinates; it is cut there into pieces short enough (``STEP_PX``) that the
lens distortion hardly bends them, then projected by :func:`lens.distort` (equal to
``camera.project``), so the outline meets :func:`vlcli.synth.render.project` at its vertices.
Discs become polygons within ``TOL_PX`` of the circle.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.pad.drawing import Disc
from vlcli.synth.lens import distort, lens
from vlcli.synth.target import PlanarTarget

STEP_PX = 1.0  # longest projected piece of a distorted edge
TOL_PX = 0.0005  # how far a disc's polygon may stray from the circle, in pixels
MAX_DISC_VERTICES = 8192
WARP_STEP_M = 0.005  # longest pad-plane piece of an edge drawn through a warp

ToCamera = Callable[[np.ndarray], np.ndarray]  # pad-plane points (N, 2) -> camera frame (N, 3)


def plane_to_camera(pose: CameraPose) -> np.ndarray:
    """3x3 ``A`` with camera-frame point ``A @ (x, y, 1)`` for the pad point (x, y, 0)."""
    Rt = pose.R_pad_cam.T
    return np.column_stack([Rt[:, 0], Rt[:, 1], -Rt @ pose.t_pad_cam_m])


def _half_planes(camera: CameraModel, pose: CameraPose) -> np.ndarray:
    """(5, 3) rows ``c`` with ``c @ (x, y, 1) >= 0`` exactly where a pad point is seen."""
    xmin, xmax, ymin, ymax = lens(camera).box
    in_camera = np.array([[0, 0, 1], [1, 0, -xmin], [-1, 0, xmax], [0, 1, -ymin], [0, -1, ymax]],
                         dtype=float)
    planes = in_camera @ plane_to_camera(pose)
    planes[0, 2] -= 1e-9  # strictly in front
    return planes


def disc_polygon(disc: Disc, camera: CameraModel, pose: CameraPose) -> np.ndarray:
    """The disc as a regular polygon of equal area, fine enough to pass for the circle."""
    info = lens(camera)
    xmin, xmax, ymin, ymax = info.box
    r_max = math.hypot(max(-xmin, xmax), max(-ymin, ymax))
    height = abs(float(pose.t_pad_cam_m[2]))
    # Nearest depth of anything visible: the camera is ``height`` above the plane and sees
    # no further than r_max off its axis.
    px_per_m = info.px_per_normalized * math.sqrt(1 + r_max ** 2) / max(height, 1e-9)
    sagitta_rad = TOL_PX / (disc.radius_m * px_per_m)  # allowed 1 - cos(pi / m)
    m = MAX_DISC_VERTICES
    if sagitta_rad >= 1e-12:
        m = math.ceil(math.pi / math.sqrt(2 * sagitta_rad))
    m = int(min(max(m, 32), MAX_DISC_VERTICES))
    r_eq = disc.radius_m * math.sqrt(2 * math.pi / (m * math.sin(2 * math.pi / m)))
    a = np.arange(m) * (2 * math.pi / m)
    x0, y0 = disc.center_m
    return np.column_stack([x0 + r_eq * np.cos(a), y0 + r_eq * np.sin(a)])


def _clip(poly: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of convex ``poly`` (N, 2) where every half-plane holds."""
    for c in planes:
        if len(poly) < 3:
            return poly[:0]
        d = poly @ c[:2] + c[2]
        inside = d >= 0
        if inside.all():
            continue
        nxt = np.roll(np.arange(len(poly)), -1)
        cross = inside != inside[nxt]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(cross, d / (d - d[nxt]), 0.0)
        # Each edge i -> i+1 contributes its start if inside, then its crossing if any.
        cand = np.stack([poly, poly + t[:, None] * (poly[nxt] - poly)], axis=1).reshape(-1, 2)
        poly = cand[np.column_stack([inside, cross]).ravel()]
    return poly


def visible_polygons(polygons: list[np.ndarray], camera: CameraModel, pose: CameraPose
                     ) -> tuple[list[int], list[np.ndarray]]:
    """Indices and pad-plane pieces of convex ``polygons`` the camera can see."""
    planes = _half_planes(camera, pose)
    sizes = np.array([len(p) for p in polygons])
    if len(polygons) == 0:
        return [], []
    verts = np.concatenate(polygons)
    d = verts @ planes[:, :2].T + planes[:, 2]
    starts = np.cumsum(sizes) - sizes
    lo = np.minimum.reduceat(d, starts, axis=0)
    hi = np.maximum.reduceat(d, starts, axis=0)
    keep, out = [], []
    for i in np.nonzero(~(hi < 0).any(axis=1))[0]:
        poly = polygons[i] if (lo[i] >= 0).all() else _clip(polygons[i], planes)
        if len(poly) >= 3:
            keep.append(int(i))
            out.append(poly)
    return keep, out


def to_pixels(polygons: list[np.ndarray], camera: CameraModel, pose: CameraPose,
              to_camera: ToCamera | None = None) -> list[np.ndarray]:
    """Visible pad-plane polygons as closed outlines (N, 2) in distorted pixels.

    ``to_camera`` maps pad-plane points (N, 2) to camera-frame points (N, 3) when the scene is
    not the flat plane seen from one pose (a curled pad, a rolling shutter:
    :mod:`vlcli.synth.world`); the edges are then first cut into pieces of at most
    :data:`WARP_STEP_M` so that a bent edge stays close to its true curve."""
    if not polygons:
        return []
    info = lens(camera)
    if to_camera is not None:
        q, sizes = _subdivide(polygons, WARP_STEP_M)
    else:
        sizes = np.array([len(p) for p in polygons])
        q = np.concatenate(polygons)
    if to_camera is None:
        cam = q @ plane_to_camera(pose)[:, :2].T + plane_to_camera(pose)[:, 2]
    else:
        cam = to_camera(q)
    n = cam[:, :2] / cam[:, 2:3]
    if info.distorted:
        starts = np.cumsum(sizes) - sizes
        nxt = np.arange(len(n)) + 1
        nxt[starts + sizes - 1] = starts
        pieces = np.ceil(np.hypot(*(n[nxt] - n).T) * info.px_per_normalized / STEP_PX)
        pieces = np.maximum(pieces, 1).astype(np.int64)
        edge = np.repeat(np.arange(len(n)), pieces)
        t = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / pieces[edge]
        n = n[edge] + t[:, None] * (n[nxt[edge]] - n[edge])
        sizes = np.add.reduceat(pieces, starts)
    px = distort(camera, n)
    return np.split(px, np.cumsum(sizes)[:-1])


def layer_polygons(target: PlanarTarget, camera: CameraModel, pose: CameraPose) -> list[np.ndarray]:
    """Every layer of the target as a convex pad-plane polygon (discs fine enough for this
    view)."""
    return [disc_polygon(s, camera, pose) if isinstance(s, Disc) else s.points_m
            for s, _ in target.layers]


def project_layers(target: PlanarTarget, camera: CameraModel, pose: CameraPose,
                   to_camera: ToCamera | None = None) -> tuple[list[int], list[np.ndarray]]:
    """The target's layers in view: their indices in ``target.layers`` and pixel outlines
    (``to_camera``: see :func:`to_pixels`)."""
    keep, pieces = visible_polygons(layer_polygons(target, camera, pose), camera, pose)
    return keep, to_pixels(pieces, camera, pose, to_camera)


def _subdivide(polygons: list[np.ndarray], step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed ``polygons`` with every edge longer than ``step_m`` cut into equal pieces, all
    in one pass: their vertices concatenated (M, 2) and each one's vertex count. A polygon
    with no edge to cut keeps its vertices exactly."""
    sizes = np.array([len(p) for p in polygons])
    a = np.concatenate(polygons)
    ends = np.cumsum(sizes)
    starts = ends - sizes
    nxt = np.arange(len(a)) + 1
    nxt[ends - 1] = starts
    b = a[nxt]
    pieces = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / step_m)).astype(np.int64)
    edge = np.repeat(np.arange(len(a)), pieces)
    t = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / pieces[edge]
    out = a[edge] + t[:, None] * (b[edge] - a[edge])
    whole = (np.maximum.reduceat(pieces, starts) == 1)[np.repeat(np.arange(len(sizes)), sizes)]
    kept = whole[edge]
    out[kept] = a[edge[kept]]
    return out, np.add.reduceat(pieces, starts)
