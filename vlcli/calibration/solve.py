"""One calibration of one lens model from matched board and image points.

Pinhole models use ``cv2.calibrateCameraExtended`` (its standard deviations and per-view
errors); the fisheye model uses ``cv2.fisheye.calibrate`` and gets the same figures from the
projection Jacobian at the solution, as OpenCV computes them for the pinhole case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.camera import FISHEYE, PINHOLE, CameraModel

PLUMB_BOB = "pinhole"
RATIONAL = "rational"
FISHEYE_MODEL = "fisheye"
MODELS = (PLUMB_BOB, RATIONAL, FISHEYE_MODEL)

# Fewest views each model is solved from; good results need ten or more.
MIN_VIEWS = {PLUMB_BOB: 4, RATIONAL: 6, FISHEYE_MODEL: 4}
DISTORTION_NAMES = {PLUMB_BOB: ("k1", "k2", "p1", "p2", "k3"),
                    RATIONAL: ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
                    FISHEYE_MODEL: ("k1", "k2", "k3", "k4")}
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy")


class CalibrationFailed(Exception):
    """OpenCV could not solve (degenerate views); the caller says what to do about it."""


@dataclass(frozen=True)
class Solution:
    camera: CameraModel
    rms_px: float
    per_view_rms_px: np.ndarray  # (views,)
    std: dict[str, float]  # standard deviation of every intrinsic, by name (px or unitless)
    rvecs: list[np.ndarray]  # board-to-camera, as OpenCV returns them
    tvecs: list[np.ndarray]
    fixed: tuple[str, ...] = ()  # distortion terms held at 0, not solved


FIXABLE = ("k1", "k2", "k3", "k4", "k5", "k6")  # the pinhole models' terms OpenCV can fix


def solve(points_board_m: list[np.ndarray], corners_px: list[np.ndarray],
          image_size: tuple[int, int], model: str = PLUMB_BOB,
          fixed: tuple[str, ...] = ()) -> Solution:
    """Calibrate ``model`` from per-view (N, 3) board points and (N, 2) image points;
    ``fixed``: radial terms (of the pinhole models) held at 0."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}")
    if fixed and (model == FISHEYE_MODEL or not set(fixed) <= set(FIXABLE)):
        raise ValueError(f"cannot fix {fixed!r} in a {model} model")
    import cv2

    obj = [np.asarray(p, dtype=np.float64).reshape(-1, 1, 3) for p in points_board_m]
    img = [np.asarray(c, dtype=np.float64).reshape(-1, 1, 2) for c in corners_px]
    try:
        if model == FISHEYE_MODEL:
            return _solve_fisheye(obj, img, image_size)
        return _solve_pinhole(obj, img, image_size, model, fixed)
    except cv2.error as exc:
        raise CalibrationFailed(exc.err) from None


def _solve_pinhole(obj, img, image_size, model, fixed=()) -> Solution:
    import cv2

    flags = cv2.CALIB_RATIONAL_MODEL if model == RATIONAL else 0
    for name in fixed:
        flags |= getattr(cv2, f"CALIB_FIX_{name.upper()}")
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    rms, K, D, rvecs, tvecs, std_intr, _std_extr, per_view = cv2.calibrateCameraExtended(
        obj, img, image_size, None, None, flags=flags, criteria=criteria)
    names = INTRINSIC_NAMES + DISTORTION_NAMES[model]
    D = np.asarray(D, dtype=float).ravel()[: len(DISTORTION_NAMES[model])]
    std = dict(zip(names, (float(v) for v in np.asarray(std_intr).ravel()[: len(names)])))
    camera = CameraModel(image_size[0], image_size[1], float(K[0, 0]), float(K[1, 1]),
                         float(K[0, 2]), float(K[1, 2]), tuple(float(v) for v in D), PINHOLE)
    return Solution(camera, float(rms), np.asarray(per_view, dtype=float).ravel(), std,
                    [np.ravel(r) for r in rvecs], [np.ravel(t) for t in tvecs], tuple(fixed))


def _solve_fisheye(obj, img, image_size) -> Solution:
    import cv2

    flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    _rms, K, D, rvecs, tvecs = cv2.fisheye.calibrate(obj, img, image_size, None, None,
                                                      flags=flags, criteria=criteria)
    D = np.asarray(D, dtype=float).ravel()
    camera = CameraModel(image_size[0], image_size[1], float(K[0, 0]), float(K[1, 1]),
                         float(K[0, 2]), float(K[1, 2]), tuple(float(v) for v in D), FISHEYE)
    rvecs = [np.ravel(r) for r in rvecs]
    tvecs = [np.ravel(t) for t in tvecs]
    residuals, jac_intr, jac_extr = [], [], []
    for o, i, r, t in zip(obj, img, rvecs, tvecs):
        projected, jac = cv2.fisheye.projectPoints(o, r, t, K, D)
        residuals.append((projected - i).ravel())
        jac = np.asarray(jac)
        jac_intr.append(jac[:, :8])  # fx, fy, cx, cy, k1..k4 (skew is fixed)
        jac_extr.append(jac[:, 8:14])  # rvec, tvec
    per_view = np.array([np.sqrt(np.mean((r.reshape(-1, 2) ** 2).sum(1))) for r in residuals])
    std_values = intrinsic_std(residuals, jac_intr, jac_extr)
    std = dict(zip(INTRINSIC_NAMES + DISTORTION_NAMES[FISHEYE_MODEL], std_values))
    total = np.concatenate(residuals)
    rms = float(np.sqrt((total ** 2).sum() / (total.size / 2)))
    return Solution(camera, rms, per_view, std, rvecs, tvecs)


def intrinsic_std(residuals: list[np.ndarray], jac_intr: list[np.ndarray],
                  jac_extr: list[np.ndarray]) -> list[float]:
    """Standard deviations of the shared (intrinsic) parameters of a bundle adjustment:
    sigma^2 times the diagonal of the inverse Schur complement of the normal matrix, the
    per-view pose blocks eliminated; sigma^2 is the residual variance."""
    p = jac_intr[0].shape[1]
    schur = np.zeros((p, p))
    n_residuals = 0
    sq = 0.0
    for r, Ji, Je in zip(residuals, jac_intr, jac_extr):
        A, B, C = Ji.T @ Ji, Ji.T @ Je, Je.T @ Je
        schur += A - B @ np.linalg.solve(C, B.T)
        n_residuals += r.size
        sq += float(r @ r)
    dof = n_residuals - p - 6 * len(residuals)
    sigma2 = sq / max(1, dof)
    cov = sigma2 * np.linalg.pinv(schur)
    return [float(np.sqrt(max(0.0, v))) for v in np.diag(cov)]
