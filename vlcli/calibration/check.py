"""How well an existing calibration fits new views of the board.

Each view's board pose is fitted with the camera held fixed (IPPE on undistorted points,
then Levenberg-Marquardt); the error is the distance, in pixels, between the corners found
and where the camera model puts them from that pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.calibration.quality import GOOD, POOR, USABLE
from vlcli.calibration.robust import Rejected, usable_views
from vlcli.calibration.views import BoardView
from vlcli.camera import CameraModel
from vlcli.errors import InputError


@dataclass(frozen=True)
class ViewCheck:
    source: str
    corners: int
    rms_px: float


@dataclass(frozen=True)
class CheckResult:
    views: list[ViewCheck]
    unusable: list[Rejected]
    rms_px: float
    recorded_rms_px: float | None
    verdict: str
    advice: tuple[str, ...]


def view_error_px(camera: CameraModel, view: BoardView) -> float:
    """RMS reprojection error of one view with the camera fixed and the pose fitted."""
    import cv2

    obj = view.points_board_m.astype(np.float64).reshape(-1, 1, 3)
    norm = camera.undistort_points(view.corners_px).reshape(-1, 1, 2)
    eye = np.eye(3)
    ok, rvec, tvec = cv2.solvePnP(obj, norm, eye, None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return float("inf")
    rvec, tvec = cv2.solvePnPRefineLM(obj, norm, eye, None, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    points_cam = view.points_board_m @ R.T + tvec.reshape(1, 3)
    residual = camera.project(points_cam) - view.corners_px
    return float(np.sqrt(np.mean((residual ** 2).sum(axis=1))))


def check_views(camera: CameraModel, views: list[BoardView], source: str = "camera") -> CheckResult:
    size = views[0].image_size if views else None
    if size is not None and size != camera.size:
        raise InputError(f"the images are {size[0]}x{size[1]} but the camera file is for "
                         f"{camera.width_px}x{camera.height_px}", source=source)
    usable, unusable = usable_views(views)
    if not usable:
        raise InputError(f"no usable view of the board in the {len(views)} images "
                         f"({len(unusable)} without enough corners)", field="--board")
    checks = []
    for view in usable:
        error = view_error_px(camera, view)
        if np.isfinite(error):
            checks.append(ViewCheck(view.source, view.count, error))
        else:
            unusable.append(Rejected(view.source, "no pose", "no board pose fits this view"))
    if not checks:
        raise InputError(f"no board pose fits any of the {len(usable)} views with this camera",
                         source=source)
    counts = np.array([c.corners for c in checks])
    errors = np.array([c.rms_px for c in checks])
    rms = float(np.sqrt(np.sum(counts * errors ** 2) / counts.sum()))
    recorded = camera.metadata.get("rms_px")
    recorded = float(recorded) if isinstance(recorded, (int, float)) else None
    verdict, advice = _verdict(rms, recorded)
    return CheckResult(checks, unusable, rms, recorded, verdict, advice)


def _verdict(rms: float, recorded: float | None) -> tuple[str, tuple[str, ...]]:
    if recorded is not None and rms > max(2.0 * recorded, recorded + 0.3):
        return POOR, ((f"the new views fit {rms:.2f} px against {recorded:.2f} px at "
                       "calibration: the lens, its focus or zoom may have changed; calibrate "
                       "again"),)
    if rms <= 0.5:
        return GOOD, ()
    if rms <= 1.0:
        return USABLE, ("sharper, steadier shots would tell the calibration's error better",)
    return POOR, (f"the new views fit {rms:.2f} px: calibrate again for this camera",)
