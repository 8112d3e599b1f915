"""``vl locate --annotate``: the image with what was found drawn on it.

Marker outlines and ids, the pad's axes (x red, y green, z blue, from the estimated pose) and
the pose as text. Without a camera file the axes are drawn through the camera the ``planar``
path estimates (focal length from the homography, principal point at the image centre).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vlcli.atomic import atomic_write
from vlcli.camera import CameraModel
from vlcli.errors import InputError, VlError
from vlcli.geometry import CameraPose
from vlcli.pipeline.locate import Located
from vlcli.pad import Pad

_OUTLINE = (0, 255, 0)
_TEXT = (255, 255, 255)
_AXES = ((0, 0, 255), (0, 255, 0), (255, 0, 0))  # BGR: x red, y green, z blue


def annotate(image: np.ndarray, result: Located, pad: Pad,
             camera: CameraModel | None) -> np.ndarray:
    """A BGR copy of ``image`` with ``result`` drawn on it."""
    import cv2

    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    scale = max(out.shape[:2]) / 1000.0
    thick = max(1, round(2 * scale))
    for d in result.detections:
        corners = np.asarray(d.corners_px, dtype=float).reshape(-1, 2)
        for start in range(0, len(corners) - 3, 4):
            quad = np.round(corners[start:start + 4] * 16).astype(np.int32)
            cv2.polylines(out, [quad], True, _OUTLINE, thick, cv2.LINE_AA, 4)
        first = tuple(int(v) for v in np.round(corners[0] * 16))
        cv2.circle(out, first, 3 * thick * 16, (0, 0, 255), -1, cv2.LINE_AA, 4)
        _text(out, f"{d.marker_id}", corners[:4].mean(axis=0), 0.6 * max(scale, 0.5), thick)
    if result.pose is not None:
        _draw_axes(out, result, pad, camera, thick)
    _text(out, _caption(result), (8, 8), 0.55 * max(scale, 0.6), thick, anchor_top_left=True)
    return out


def _caption(result: Located) -> str:
    if result.error:
        return f"error: {result.error}"
    if not result.found:
        return result.reason or "no pad found"
    x, y, z = result.position_m
    roll, pitch, yaw = result.rpy_deg
    pose = result.pose
    cal = "" if result.calibrated else " (uncalibrated)"
    return (f"x {x:.3f} y {y:.3f} z {z:.3f} m  roll {roll:.1f} pitch {pitch:.1f} "
            f"yaw {yaw:.1f} deg  markers {','.join(map(str, pose.marker_ids))}  "
            f"{pose.reprojection_px:.2f} px  {pose.estimator}{cal}")


def _draw_axes(out: np.ndarray, result: Located, pad: Pad, camera: CameraModel | None,
               thick: int) -> None:
    import cv2

    cam = camera or _estimated_camera(result, pad, out.shape[1], out.shape[0])
    if cam is None:
        return
    length = _axis_length_m(pad)
    pts = np.array([[0, 0, 0], [length, 0, 0], [0, length, 0], [0, 0, length]], dtype=float)
    pose = CameraPose(result.pose.R_pad_cam, result.pose.t_pad_cam_m)
    in_cam = pose.pad_to_cam(pts)
    if np.any(in_cam[:, 2] <= 1e-6):
        return
    px = cam.project(in_cam)
    if not np.all(np.isfinite(px)) or np.abs(px).max() > 1e5:
        return
    origin = tuple(int(v) for v in np.round(px[0] * 16))
    for k in range(3):
        tip = tuple(int(v) for v in np.round(px[k + 1] * 16))
        cv2.line(out, origin, tip, _AXES[k], thick + 1, cv2.LINE_AA, 4)


def _estimated_camera(result: Located, pad: Pad, width: int,
                      height: int) -> CameraModel | None:
    """The camera the uncalibrated path implies: focal length from the pad's homography."""
    from vlcli.estimation.planar_estimator import PlanarEstimator

    try:
        solution = PlanarEstimator(pad, None).solve(list(result.detections), (width, height))
    except VlError:
        return None
    if solution is None:
        return None
    (cx, cy), f = solution.camera.principal_point_px, solution.camera.focal_px
    return CameraModel(width, height, f, f, cx, cy)


def _axis_length_m(pad: Pad) -> float:
    w, h = pad.size_m
    if w > 0 and h > 0:
        return 0.25 * min(w, h)
    sizes = [m.size_m for m in pad.markers] + [p.sizes_m[0] for p in pad.nested_squares]
    return 0.75 * max(sizes) if sizes else 0.1


def _text(out: np.ndarray, text: str, at, font_scale: float, thick: int,
          anchor_top_left: bool = False) -> None:
    import cv2

    font = cv2.FONT_HERSHEY_SIMPLEX
    (w, h), base = cv2.getTextSize(text, font, font_scale, thick)
    x, y = int(round(at[0])), int(round(at[1]))
    if anchor_top_left:
        y += h
    else:
        x, y = x - w // 2, y + h // 2
    cv2.rectangle(out, (x - 3, y - h - 3), (x + w + 3, y + base + 1), (0, 0, 0), -1)
    cv2.putText(out, text, (x, y), font, font_scale, _TEXT, thick, cv2.LINE_AA)


def output_path(directory: Path, image_name: str, taken: set[str]) -> Path:
    """Where the annotated copy of ``image_name`` goes: DIR/<stem>.png, frames of a video as
    DIR/<stem>_<frame>.png, a numbered suffix when two inputs share a name."""
    stem, sep, frame = image_name.rpartition("#")
    if not (sep and frame.isdigit()):  # not a video frame ("a#b.png" is a file name)
        stem, frame = image_name, ""
    name = Path(stem).stem + (f"_{int(frame):06d}" if frame else "")
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}-{n}"
    taken.add(candidate)
    return directory / f"{candidate}.png"


def write_image(path: Path, image: np.ndarray) -> None:
    """Write atomically: a temporary file beside ``path``, then renamed over it."""
    import cv2

    def write(tmp: Path) -> None:
        if not cv2.imwrite(str(tmp), image):
            raise InputError("cannot write the annotated image", source=str(path))

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot write the annotated image: {exc.strerror or exc}",
                         source=str(path)) from None
    atomic_write(path, write)