"""Which parts of a target a pose sees, and poses chosen for what they see."""

from __future__ import annotations

import math

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose, look_down_pose
from vlcli.pad import Marker
from vlcli.synth.lens import lens
from vlcli.synth.outline import layer_polygons, to_pixels, visible_polygons
from vlcli.synth.raster import spans
from vlcli.synth.render import project
from vlcli.synth.target import PlanarTarget

VIEWS = ("full", "partial", "none", "any")


def _inside_image(outline_px: np.ndarray, camera: CameraModel, margin_px: float) -> bool:
    u, v = outline_px[:, 0], outline_px[:, 1]
    return bool((u >= margin_px).all() and (u <= camera.width_px - 1 - margin_px).all()
                and (v >= margin_px).all() and (v <= camera.height_px - 1 - margin_px).all())


def wholly_visible(polygons_m: list[np.ndarray], camera: CameraModel, pose: CameraPose,
                   margin_px: float = 0.0) -> np.ndarray:
    """Per convex pad polygon, whether all of it is in the image (``margin_px`` clear of the
    border), in front of the camera."""
    keep, pieces = visible_polygons(polygons_m, camera, pose)
    whole = [i for i, p in zip(keep, pieces)
             if len(p) == len(polygons_m[i]) and np.array_equal(p, polygons_m[i])]
    out = np.zeros(len(polygons_m), bool)
    for i, outline in zip(whole, to_pixels([polygons_m[i] for i in whole], camera, pose)):
        out[i] = _inside_image(outline, camera, margin_px)
    return out


def visible_markers(target: PlanarTarget, camera: CameraModel, pose: CameraPose,
                    margin_px: float = 0.0) -> list[tuple[Marker, np.ndarray]]:
    """The target's markers wholly inside the image, with their exact corners (4, 2) in
    OpenCV's order."""
    if not target.markers:
        return []
    seen = wholly_visible([m.outline_pad_m() for m in target.markers], camera, pose, margin_px)
    return [(m, project(m.corners_pad_m(), camera, pose))
            for m, ok in zip(target.markers, seen) if ok]


def view_of(target: PlanarTarget, camera: CameraModel, pose: CameraPose,
            margin_px: float = 0.0) -> str:
    """``"full"`` when everything printed on the target is in the image, ``"none"`` when
    nothing printed is, else ``"partial"``."""
    polygons = layer_polygons(target, camera, pose)[1:]  # layer 0 is the blank sheet
    if not polygons:
        return "none"
    if wholly_visible(polygons, camera, pose, margin_px).all():
        return "full"
    keep, pieces = visible_polygons(polygons, camera, pose)
    if keep and len(spans(to_pixels(pieces, camera, pose), camera.height_px, camera.width_px)[0]):
        return "partial"
    return "none"


def sample_pose(rng: np.random.Generator, target: PlanarTarget, camera: CameraModel,
                view: str = "full", height_m: tuple[float, float] = (0.5, 3.0),
                tilt_deg: float = 20.0, offset_m: float | None = None,
                attempts: int = 2000) -> CameraPose:
    """A random downward-looking pose whose view of the target is ``view`` (see
    :func:`view_of`; ``"any"`` accepts all): height uniform in ``height_m``, yaw uniform,
    tilt up to ``tilt_deg`` in a random direction, the camera above a point up to
    ``offset_m`` (default: as far as the target and the view allow) from the pad centre."""
    if view not in VIEWS:
        raise ValueError(f"view must be one of {VIEWS}, not {view!r}")
    xmin, xmax, ymin, ymax = lens(camera).box
    reach = max(-xmin, xmax, -ymin, ymax)
    bx0, by0, bx1, by1 = target.bounds_m
    for _ in range(attempts):
        h = rng.uniform(*height_m)
        r = offset_m if offset_m is not None else max(bx1 - bx0, by1 - by0) / 2 + h * reach
        x, y = rng.uniform(-r, r, 2) + [(bx0 + bx1) / 2, (by0 + by1) / 2]
        tilt = tilt_deg * math.sqrt(rng.uniform())
        direction = rng.uniform(0, 2 * math.pi)
        pose = look_down_pose(x, y, h, rng.uniform(-180, 180), tilt * math.cos(direction),
                              tilt * math.sin(direction))
        if view == "any" or view_of(target, camera, pose) == view:
            return pose
    raise ValueError(f"no pose with a {view} view of {target.name or 'the target'} in "
                     f"{attempts} tries (heights {height_m} m, offset {offset_m} m)")


def interpolate_poses(start: CameraPose, end: CameraPose, count: int) -> list[CameraPose]:
    """``count`` poses evenly from ``start`` to ``end`` (both included): position linear,
    rotation along the shortest arc. Render them all and average for motion blur."""
    import cv2

    rvec, _ = cv2.Rodrigues(start.R_pad_cam.T @ end.R_pad_cam)
    out = []
    for f in np.linspace(0.0, 1.0, count) if count > 1 else [0.5]:
        step, _ = cv2.Rodrigues(rvec * f)
        out.append(CameraPose(start.R_pad_cam @ step,
                              start.t_pad_cam_m + f * (end.t_pad_cam_m - start.t_pad_cam_m)))
    return out


def descent_poses(count: int, *, start_m: float = 20.0, end_m: float = 0.2, rate_hz: float = 30.0,
                  seed: int = 0, sway: float = 0.12, tilt_deg: float = 8.0,
                  yaw_rate_dps: float = 15.0) -> list[tuple[float, CameraPose]]:
    """``(t_s, pose)`` of a downward camera descending from ``start_m`` to ``end_m`` over
    ``count`` frames at ``rate_hz`` (height falling geometrically, as a landing slows), the
    vehicle swaying about the pad (``sway`` of the height, so the pad stays in view), rolling
    and pitching up to ``tilt_deg`` at ~0.4-0.9 Hz and turning at ``yaw_rate_dps``; seeded."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.4, 0.9, 4)  # Hz: sway x, y, roll, pitch
    phase = rng.uniform(0, 2 * math.pi, 4)
    yaw0 = rng.uniform(0, 360)
    out = []
    for i in range(count):
        t = i / rate_hz
        u = i / max(count - 1, 1)
        h = start_m * (end_m / start_m) ** u
        s = np.sin(2 * math.pi * f * t + phase)
        out.append((t, look_down_pose(sway * h * s[0], sway * h * s[1], h,
                                      yaw0 + yaw_rate_dps * t, tilt_deg * s[2],
                                      tilt_deg * s[3])))
    return out
