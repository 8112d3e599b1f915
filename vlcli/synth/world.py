"""The scene beyond a flat pad under a global shutter: a curled pad surface, a rolling shutter,
the vehicle's own shadow and the sun's glare on the pad (docs/synth.md, "An imperfect world").

Geometry (curl, rolling shutter) is a map from pad-plane points to camera-frame points that
the renderer draws every vertex through (:func:`scene_to_camera`, fast mode) and the truth
projects the marker corners through (:func:`project_scene`), so the two agree exactly at the
corners. Light (shadow, glare) multiplies or adds to the ideal scene before the camera's own
effects (:mod:`vlcli.synth.effects`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.estimation import rolling_shutter
from vlcli.geometry import CameraPose

SUN_DIAMETER_RAD = 0.0093  # the sun's angular size: a shadow's penumbra
RS_ITERATIONS = 3  # fixed-point steps for each point's row time: each shrinks the error by
# the image's motion in rows per row time (~1e-2), so three leave ~1e-6 px

Surface = Callable[[np.ndarray], np.ndarray]  # pad-plane points (N, 2) -> height above it (N,)


@dataclass(frozen=True)
class Motion:
    """The camera's motion during a frame: velocity in the pad frame and body rates in the
    camera frame (constant over the frame)."""

    v_pad_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    omega_cam_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def pose_at(self, pose: CameraPose, dt_s: float) -> CameraPose:
        """``pose`` moved on ``dt_s`` seconds."""
        import cv2

        step, _ = cv2.Rodrigues(np.asarray(self.omega_cam_radps, float) * dt_s)
        return CameraPose(pose.R_pad_cam @ step,
                          pose.t_pad_cam_m + np.asarray(self.v_pad_mps, float) * dt_s)


def camera_points(points_pad: np.ndarray, pose: CameraPose, motion: Motion | None = None,
                  dt_s: np.ndarray | float = 0.0) -> np.ndarray:
    """Pad-frame points (N, 3) in the camera frame at ``pose`` moved on ``dt_s`` (per point)."""
    p = np.asarray(points_pad, float).reshape(-1, 3)
    if motion is None:
        return pose.pad_to_cam(p)
    dt = np.broadcast_to(np.asarray(dt_s, float), (len(p),))[:, None]
    centre = pose.t_pad_cam_m + np.asarray(motion.v_pad_mps, float) * dt
    cam0 = (p - centre) @ pose.R_pad_cam  # R^T (p - c) per row
    return rolling_shutter.rotate(cam0, -np.asarray(motion.omega_cam_radps, float) * dt)


def row_time_s(rows_px: np.ndarray, camera: CameraModel, readout_s: float) -> np.ndarray:
    """When each image row is exposed, relative to the middle row (the frame's time): the
    rows are read one after another, top to bottom, over ``readout_s``."""
    return rolling_shutter.row_time_s(rows_px, camera.height_px, readout_s)


def scene_points(points_xy: np.ndarray, surface: Surface | None) -> np.ndarray:
    """Pad-plane points (N, 2) on the pad's surface (N, 3): lifted by ``surface``."""
    xy = np.asarray(points_xy, float).reshape(-1, 2)
    z = surface(xy) if surface is not None else np.zeros(len(xy))
    return np.column_stack([xy, z])


def scene_to_camera(camera: CameraModel, pose: CameraPose, *, surface: Surface | None = None,
                    motion: Motion | None = None, readout_s: float = 0.0):
    """The renderer's ``to_camera`` for a curled pad and/or a rolling shutter; ``None`` when
    the scene is the flat plane seen from ``pose`` alone."""
    rolling = motion is not None and readout_s > 0
    if surface is None and not rolling:
        return None
    from vlcli.synth.lens import distort

    def to_camera(xy: np.ndarray) -> np.ndarray:
        pts = scene_points(xy, surface)
        cam = camera_points(pts, pose)
        if not rolling:
            return cam
        for _ in range(RS_ITERATIONS):
            with np.errstate(divide="ignore", invalid="ignore"):
                n = cam[:, :2] / cam[:, 2:3]
            rows = distort(camera, np.nan_to_num(n))[:, 1]
            rows = np.clip(rows, -camera.height_px, 2 * camera.height_px)
            cam = camera_points(pts, pose, motion, row_time_s(rows, camera, readout_s))
        return cam

    return to_camera


def project_scene(points_xy: np.ndarray, camera: CameraModel, pose: CameraPose, *,
                  surface: Surface | None = None, motion: Motion | None = None,
                  readout_s: float = 0.0) -> np.ndarray:
    """Exact pixels (N, 2) of pad-plane points (N, 2) in the scene the renderer draws."""
    warp = scene_to_camera(camera, pose, surface=surface, motion=motion, readout_s=readout_s)
    if warp is None:
        return camera.project(pose.pad_to_cam(scene_points(points_xy, None)))
    return camera.project(warp(np.asarray(points_xy, float).reshape(-1, 2)))


# ---- light ----------------------------------------------------------------------------------


def sun_direction(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit vector toward the sun in the pad frame (z up); azimuth counter-clockwise from +x."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def vehicle_outline(span_m: float) -> list[tuple[np.ndarray, float]]:
    """A quadcopter seen from above, body frame (x forward, y left), as convex pieces and their
    opacity: a body, four arms to the motors at ``span_m`` diagonal, four spinning rotors
    (mostly see-through)."""
    arm, body = span_m / 2, 0.25 * span_m
    pieces = [(np.array([[body / 2, body / 2], [-body / 2, body / 2], [-body / 2, -body / 2],
                         [body / 2, -body / 2]]), 1.0)]
    width = 0.06 * span_m
    rotor = 0.22 * span_m
    for k in range(4):
        a = math.radians(45 + 90 * k)
        d, n = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
        pieces.append((np.array([n * width / 2, d * arm + n * width / 2,
                                 d * arm - n * width / 2, -n * width / 2]), 1.0))
        t = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        pieces.append((d * arm + rotor * np.column_stack([np.cos(t), np.sin(t)]), 0.25))
    return pieces


def shadow_polygons(pose: CameraPose, sun: np.ndarray, span_m: float
                    ) -> list[tuple[np.ndarray, float]]:
    """The vehicle's shadow on the pad plane: its outline (centred on the camera, turned with
    the image's top) cast along the sun's rays from the camera's height."""
    c = pose.t_pad_cam_m
    height = float(c[2])
    if sun[2] <= 0 or height <= 0:
        return []
    up_image = -pose.R_pad_cam[:2, 1]  # the image's top, in the pad plane
    yaw = math.atan2(up_image[1], up_image[0])
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    centre = c[:2] - height * sun[:2] / sun[2]
    return [(poly @ rot.T + centre, opacity) for poly, opacity in vehicle_outline(span_m)]


def shadow_factor(camera: CameraModel, pose: CameraPose, sun: np.ndarray, depth: float,
                  span_m: float, oversample: int = 2) -> np.ndarray:
    """(H, W) light left on the ground: 1 in the sun, ``1 - depth`` in the vehicle's full
    shadow, softened by the sun's penumbra."""
    import cv2

    from vlcli.synth.outline import to_pixels, visible_polygons
    from vlcli.synth.raster import paint

    h, w = camera.height_px, camera.width_px
    pieces = shadow_polygons(pose, sun, span_m)
    out = np.ones((h, w), np.float32)
    if not pieces or depth <= 0:
        return out
    keep, visible = visible_polygons([p for p, _ in pieces], camera, pose)
    if not keep:
        return out
    k = oversample
    outlines = to_pixels(visible, camera, pose)
    shade = np.zeros((h, w), np.float32)
    # Only the pixels the outlines reach can be shaded: the masks are averaged down and
    # combined over that window alone (the same k x k block averages as the whole frame's).
    pts = np.concatenate(outlines)
    c0, r0 = (max(int(math.floor(v)) - 2, 0) for v in pts.min(axis=0))
    c1, r1 = (min(int(math.ceil(v)) + 3, n) for v, n in zip(pts.max(axis=0), (w, h)))
    if c1 <= c0 or r1 <= r0:
        return out
    window = shade[r0:r1, c0:c1]
    # One paint per opacity, the see-through rotors first, the solid parts over them.
    for opacity in sorted({pieces[i][1] for i in keep}):
        group = [o for i, o in zip(keep, outlines) if pieces[i][1] == opacity]
        mask = paint(np.zeros((h * k, w * k), np.uint8), group, [255] * len(group), scale=k)
        alpha = cv2.resize(mask[k * r0:k * r1, k * c0:k * c1], (c1 - c0, r1 - r0),
                           interpolation=cv2.INTER_AREA).astype(np.float32) / 255
        np.maximum(window, alpha * opacity, out=window)
    height = float(pose.t_pad_cam_m[2])
    penumbra_m = SUN_DIAMETER_RAD * height / sun[2]
    sigma_px = 0.5 * penumbra_m * camera.fx / max(height, 1e-6)
    if sigma_px > 0.3:
        shade = blur_near(shade, sigma_px)
    return 1 - depth * shade


_ALIGN_PX = 64  # column multiple of a partial blur (OpenCV's vector loops: see blur_near)


def blur_near(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """``cv2.GaussianBlur(image, (0, 0), sigma_px, borderType=BORDER_REPLICATE)`` of a
    non-negative float32 image that is zero but for a patch (a shadow), blurred over the
    patch and the kernel's reach only: bit for bit the whole frame's blur (tested), which is
    exactly zero beyond. The window's columns start and end on multiples of ``_ALIGN_PX`` (or
    the image's edges), so OpenCV's vector loops meet every pixel as they do in the whole
    frame; otherwise the last bit can differ."""
    import cv2

    rows, cols = np.flatnonzero(image.max(axis=1) > 0), np.flatnonzero(image.max(axis=0) > 0)
    if not len(rows):
        return image
    h, w = image.shape
    reach = int(round(8 * sigma_px + 1)) // 2 + 2  # OpenCV's float kernel: 8 sigma + 1 wide
    r0, r1 = max(rows[0] - reach, 0), min(rows[-1] + 1 + reach, h)
    c0 = max(cols[0] - reach, 0) // _ALIGN_PX * _ALIGN_PX
    c1 = min(-(-(cols[-1] + 1 + reach) // _ALIGN_PX) * _ALIGN_PX, w)
    out = np.zeros_like(image)
    out[r0:r1, c0:c1] = cv2.GaussianBlur(np.ascontiguousarray(image[r0:r1, c0:c1]), (0, 0),
                                         sigma_px, borderType=cv2.BORDER_REPLICATE)
    return out


def mirror_point(pose: CameraPose, sun: np.ndarray) -> np.ndarray:
    """Where on the pad plane the camera sees the sun reflected (x, y)."""
    c = pose.t_pad_cam_m
    return c[:2] + c[2] * sun[:2] / sun[2]


def glare(camera: CameraModel, pose: CameraPose, sun: np.ndarray, level: float,
          width_deg: float, bounds_m: tuple[float, float, float, float],
          step_px: int = 4) -> np.ndarray:
    """(H, W) grey levels the sun's specular reflection adds on the glossy printed sheet
    (``bounds_m``): ``level`` where the view ray is the mirror of the sun's, falling off as a
    Gaussian of the angle between them (``width_deg``, the gloss). Computed every ``step_px``
    pixels and interpolated (it is smooth)."""
    import cv2

    h, w = camera.height_px, camera.width_px
    if level <= 0 or sun[2] <= 0:
        return np.zeros((h, w), np.float32)
    shape, xy1, map_x, map_y = _glare_grid(camera, step_px)
    rays = xy1 @ pose.R_pad_cam.T
    c = pose.t_pad_cam_m
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -c[2] / rays[:, 2]
    ground = c[:2] + s[:, None] * rays[:, :2]
    view = -rays / np.linalg.norm(rays, axis=1, keepdims=True)
    mirrored = np.array([-sun[0], -sun[1], sun[2]])
    angle = np.arccos(np.clip(view @ mirrored, -1, 1))
    x0, y0, x1, y1 = bounds_m
    on = (s > 0) & (ground[:, 0] >= x0) & (ground[:, 0] <= x1) & (ground[:, 1] >= y0) \
        & (ground[:, 1] <= y1)
    value = np.where(on, level * np.exp(-0.5 * (angle / math.radians(width_deg)) ** 2), 0.0)
    coarse = value.reshape(shape).astype(np.float32)
    return cv2.remap(coarse, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


@functools.lru_cache(maxsize=4)
def _glare_grid(camera: CameraModel, step_px: int):
    """What :func:`glare` computes once per camera: the (rows, cols) shape of its samples,
    their rays (N, 3: the normalised pixel centres every ``step_px``, and 1) and the remap
    maps (H, W) that put the sample centres back onto the full grid exactly."""
    from vlcli.synth.lens import lens

    h, w = camera.height_px, camera.width_px
    corners = lens(camera).corners_xy
    rows, cols = np.arange(0, h, step_px), np.arange(0, w, step_px)
    centre = 0.25 * (corners[rows][:, cols] + corners[rows + 1][:, cols]
                     + corners[rows][:, cols + 1] + corners[rows + 1][:, cols + 1])
    xy = centre.reshape(-1, 2)
    xy1 = np.column_stack([xy, np.ones(len(xy))])
    map_x = np.ascontiguousarray(np.broadcast_to(
        (np.arange(w, dtype=np.float32) / step_px)[None, :], (h, w)))
    map_y = np.ascontiguousarray(np.broadcast_to(
        (np.arange(h, dtype=np.float32) / step_px)[:, None], (h, w)))
    for a in (xy1, map_x, map_y):
        a.setflags(write=False)
    return (len(rows), len(cols)), xy1, map_x, map_y
