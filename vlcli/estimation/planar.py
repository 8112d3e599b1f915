"""Seed 000: positions on the ground plane from reference points, no calibration needed.

- :func:`fit_ground_homography`: the image-to-ground homography from >= 4 reference points
  (normalised DLT, then the image reprojection error minimised), with per-point residuals.
- :func:`image_to_ground`: any image point on the ground plane.
- :func:`cross_ratio_locate`: seed 000's construction: a target from two lines of three
  collinear references each, by the cross-ratio along each line and one intersection.
- :func:`camera_from_homography`: the camera's ground point and height; without intrinsics the
  focal length comes from the homography itself (:func:`estimate_focal_px`: square pixels,
  principal point at the image centre).

The ``planar`` estimator plugin (:mod:`vlcli.estimation.planar_estimator`) runs this on a pad's
marker corners.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import InputError, VlError
from vlcli.estimation.focal import inverse_focal_squared
from vlcli.estimation.homography import ground_to_image_homography
from vlcli.geometry import CameraPose


@dataclass(frozen=True)
class GroundFit:
    """A fitted image-to-ground homography and how well each reference fits it."""

    H: np.ndarray  # (3, 3) image pixels -> ground metres (homogeneous, H[2, 2] = 1)
    rms_px: float  # RMS image distance between observed and reprojected references
    residuals_px: np.ndarray  # (N, 2) reprojected minus observed, pixels
    residuals_m: np.ndarray  # (N, 2) mapped-to-ground minus true, metres

    @property
    def H_ground_to_image(self) -> np.ndarray:
        H = np.linalg.inv(self.H)
        return H / H[2, 2]


def _points(values, what: str, source: str | None) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers", source=source) from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InputError(f"{what} must be N rows of 2 numbers, got shape {arr.shape}",
                         source=source)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} has a value that is not a finite number", source=source)
    return arr


def _label(names, i: int) -> str:
    return str(names[i]) if names is not None else f"#{i + 1}"


def _check_general_position(pts: np.ndarray, what: str, names, source: str | None) -> None:
    """Refuse point sets from which no homography follows: fewer than 4 distinct points, or all
    but at most one on one line (then every 4 of them have 3 collinear). Memory and time grow
    linearly with the points (a k-d tree for the repeats), so any number can be checked."""
    from scipy.spatial import cKDTree

    extent = float(np.ptp(pts, axis=0).max())
    tol = 1e-6 * max(extent, 1e-12)
    dist, nearest = cKDTree(pts).query(pts, k=2)  # each point itself and its nearest other
    gap = np.where(nearest[:, 0] == np.arange(len(pts)), dist[:, 1], dist[:, 0])
    repeated = np.flatnonzero(gap <= tol)
    if len(repeated):
        i = int(repeated[0])  # the first point with a repeat; its first repeat after it
        close = np.flatnonzero(np.linalg.norm(pts - pts[i], axis=1) <= tol)
        j = int(close[close != i].min())
        raise InputError(f"{what} {_label(names, i)} and {_label(names, j)} are the same point "
                         f"{tuple(float(v) for v in np.round(pts[j], 6))}", source=source)
    # A line holding all but one point holds 3 of the first 4, so it runs through 2 of them.
    first = range(min(len(pts), 4))
    best = None
    for i, j in ((a, b) for a in first for b in first if a < b):
        d = (pts[j] - pts[i]) / np.linalg.norm(pts[j] - pts[i])
        on_line = np.abs((pts - pts[i]) @ np.array([-d[1], d[0]])) <= tol
        if best is None or on_line.sum() > best.sum():
            best = on_line
    if best is not None and best.sum() >= len(pts) - 1:
        listed = ", ".join(_label(names, k) for k in np.flatnonzero(best))
        raise InputError(f"{what} {listed} are collinear: a homography needs 4 references "
                         "with no 3 on one line", source=source)


def _check_one_side_of_horizon(H_gi: np.ndarray, world: np.ndarray, names, source) -> None:
    """Every reference must be in front of the camera: on one side of the fitted homography's
    horizon (the sign of its third coordinate). References across it cannot all be seen on
    one plane by one camera: a mistyped coordinate, or points of two images mixed."""
    depth = np.column_stack([world, np.ones(len(world))]) @ H_gi[2]
    behind = depth < 0 if np.sum(depth > 0) >= np.sum(depth < 0) else depth > 0
    if np.any(behind):
        listed = ", ".join(_label(names, k) for k in np.flatnonzero(behind))
        raise InputError(f"references {listed} lie beyond the horizon of the homography the "
                         "others fit: no one camera sees them all on one ground plane (a "
                         "mistyped coordinate?)", source=source)


def fit_ground_homography(world_xy_m, image_uv_px, *, names=None,
                          source: str | None = None) -> GroundFit:
    """The homography taking image pixels to ground metres, from >= 4 reference points.

    ``names`` (optional, one per point) label the points in error messages; ``source`` names
    the file they came from.
    """
    world = _points(world_xy_m, "world coordinates", source)
    image = _points(image_uv_px, "image coordinates", source)
    if len(world) != len(image):
        raise InputError(f"{len(world)} world points but {len(image)} image points", source=source)
    if len(world) < 4:
        raise InputError(f"a homography needs at least 4 reference points, got {len(world)}",
                         source=source)
    _check_general_position(world, "world points", names, source)
    _check_general_position(image, "image points", names, source)
    H_gi = ground_to_image_homography(world, image)
    if not np.all(np.isfinite(H_gi)) or abs(np.linalg.det(H_gi)) < 1e-300:
        raise InputError("the reference points do not determine a homography", source=source)
    _check_one_side_of_horizon(H_gi, world, names, source)
    H = np.linalg.inv(H_gi)
    H /= H[2, 2]
    reprojected = _apply(H_gi, world)
    residuals_px = reprojected - image
    residuals_m = _apply(H, image) - world
    rms = float(np.sqrt(np.mean(np.sum(residuals_px**2, axis=1))))
    return GroundFit(H=H, rms_px=rms, residuals_px=residuals_px, residuals_m=residuals_m)


def _apply(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    p = np.column_stack([xy, np.ones(len(xy))]) @ np.asarray(H, dtype=float).T
    with np.errstate(divide="ignore", invalid="ignore"):
        return p[:, :2] / p[:, 2:3]


def image_to_ground(H: np.ndarray, uv_px) -> np.ndarray:
    """Image points (N, 2) or one point (2,) on the ground, metres; beyond the horizon: nan."""
    uv = np.asarray(uv_px, dtype=float)
    out = _apply(H, uv.reshape(-1, 2))
    return out.reshape(uv.shape)


# --- Seed 000's cross-ratio construction ---------------------------------------------------


@dataclass(frozen=True)
class ReferenceLine:
    """Three (or more) collinear references, on the ground and in the image."""

    world_xy_m: np.ndarray  # (K, 2)
    image_uv_px: np.ndarray  # (K, 2)

    def _axes(self):
        w0 = self.world_xy_m[0]
        dw = self.world_xy_m[-1] - w0
        dw = dw / np.linalg.norm(dw)
        centre = self.image_uv_px.mean(axis=0)
        # the image line: principal direction of the (slightly noisy) image points
        _, _, vt = np.linalg.svd(self.image_uv_px - centre)
        return w0, dw, centre, vt[0]

    def image_line(self) -> np.ndarray:
        """Homogeneous image line (a, b, c) with a u + b v + c = 0."""
        _, _, centre, d = self._axes()
        n = np.array([-d[1], d[0]])
        return np.array([n[0], n[1], -n @ centre])

    def to_world(self, uv_on_line: np.ndarray) -> np.ndarray:
        """An image point on this line to its ground point, by the cross-ratio of the three
        references (a 1-D projective map fitted to them)."""
        w0, dw, centre, d = self._axes()
        t = (self.world_xy_m - w0) @ dw
        s = (self.image_uv_px - centre) @ d
        # t = (a s + b) / (c s + 1): the same cross-ratio on both lines.
        A = np.column_stack([s, np.ones_like(s), -s * t])
        a, b, c = np.linalg.lstsq(A, t, rcond=None)[0]
        s_q = (np.asarray(uv_on_line, dtype=float) - centre) @ d
        return w0 + dw * (a * s_q + b) / (c * s_q + 1.0)


def _meet(l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    p = np.cross(l1, l2)
    if abs(p[2]) < 1e-12 * np.linalg.norm(p):
        raise VlError("the construction lines are parallel; choose other reference lines")
    return p[:2] / p[2]


def _join(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.cross(np.append(p, 1.0), np.append(q, 1.0))


def cross_ratio_locate(line_a: ReferenceLine, line_b: ReferenceLine, uv_px) -> np.ndarray:
    """Seed 000's target positioning: the ground point (2,) of image point ``uv_px``.

    A line from a reference on line A through the target meets line B at D (its ground point
    from B's cross-ratio); a line from a reference on B through the target meets A at D'. The
    target is where the ground lines (reference, D) and (reference, D') cross.
    """
    target = np.asarray(uv_px, dtype=float)
    best = None
    for ia, ib in itertools.product(range(len(line_a.image_uv_px)), range(len(line_b.image_uv_px))):
        pa, pb = line_a.image_uv_px[ia], line_b.image_uv_px[ib]
        da, db = target - pa, target - pb
        norms = max(float(np.linalg.norm(da) * np.linalg.norm(db)), 1e-12)
        sine = abs(da[0] * db[1] - da[1] * db[0]) / norms
        if best is None or sine > best[0]:
            best = (sine, ia, ib)
    _, ia, ib = best
    d_on_b = _meet(_join(line_a.image_uv_px[ia], target), line_b.image_line())
    d_on_a = _meet(_join(line_b.image_uv_px[ib], target), line_a.image_line())
    D_b, D_a = line_b.to_world(d_on_b), line_a.to_world(d_on_a)
    return _meet(_join(line_a.world_xy_m[ia], D_b), _join(line_b.world_xy_m[ib], D_a))


# --- The camera from the homography -------------------------------------------------------


def estimate_focal_px(H_ground_to_image: np.ndarray, principal_point_px) -> float:
    """The focal length (pixels) that makes the homography a rotation + translation, for square
    pixels and a known principal point (:func:`vlcli.estimation.focal.inverse_focal_squared`).
    Only a view with no perspective at all is refused here; how well the view determines it is
    :func:`vlcli.estimation.focal.estimate_focal`'s to say."""
    w = inverse_focal_squared(H_ground_to_image, principal_point_px)
    if not np.isfinite(w) or w <= 1e-18:
        raise VlError("cannot estimate the focal length from these references (the view shows "
                      "too little perspective); give a camera file")
    return float(1.0 / np.sqrt(w))


def pose_from_homography(H_ground_to_image: np.ndarray, K: np.ndarray) -> CameraPose:
    """Camera pose in the ground frame (x, y on the ground, z up) from the ground-to-image
    homography in undistorted pixels (Zhang's decomposition, rotation made orthonormal)."""
    M = np.linalg.solve(K, H_ground_to_image)
    scale = 2.0 / (np.linalg.norm(M[:, 0]) + np.linalg.norm(M[:, 1]))
    if M[2, 2] * scale < 0:  # the ground origin must be in front of the camera
        scale = -scale
    r1, r2, t = M[:, 0] * scale, M[:, 1] * scale, M[:, 2] * scale
    u, _, vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R_cam_ground = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    R_ground_cam = R_cam_ground.T
    return CameraPose(R_ground_cam, -R_ground_cam @ t)


@dataclass(frozen=True)
class CameraFromGround:
    pose: CameraPose  # in the ground frame
    focal_px: float
    focal_estimated: bool  # True: from the homography (square pixels, central principal point)
    principal_point_px: tuple[float, float]

    @property
    def ground_point_m(self) -> np.ndarray:
        return self.pose.t_pad_cam_m[:2]

    @property
    def height_m(self) -> float:
        return float(self.pose.t_pad_cam_m[2])


def camera_from_homography(fit_or_H, camera: CameraModel | None = None,
                           image_size_px: tuple[int, int] | None = None,
                           focal_px: float | None = None) -> CameraFromGround:
    """The camera's ground point and height from an image-to-ground homography.

    With ``camera`` its K is used: fit the homography to :func:`ideal_pixels` of the observed
    points (distortion removed). Without, the principal point is the centre of
    ``image_size_px`` and the focal length ``focal_px`` if given, else estimated from the
    homography (ungated: see :mod:`vlcli.estimation.focal` for whether the view determines it).
    """
    H = fit_or_H.H if isinstance(fit_or_H, GroundFit) else np.asarray(fit_or_H, dtype=float)
    H_gi = np.linalg.inv(H)
    if camera is not None:
        K, estimated = camera.K, False
    else:
        if image_size_px is None:
            raise InputError("without a camera file the image size is needed to estimate the "
                             "focal length (principal point at the image centre)")
        cx, cy = image_centre_px(image_size_px)
        estimated = focal_px is None
        f = estimate_focal_px(H_gi, (cx, cy)) if estimated else float(focal_px)
        K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    pose = pose_from_homography(H_gi, K)
    return CameraFromGround(pose, float(K[0, 0]), estimated, (float(K[0, 2]), float(K[1, 2])))


def image_centre_px(image_size_px: tuple[int, int]) -> tuple[float, float]:
    """The principal point the uncalibrated paths assume: the image centre (pixel centres at
    whole numbers)."""
    width, height = image_size_px
    return (width - 1) / 2.0, (height - 1) / 2.0


def ideal_pixels(camera: CameraModel, uv_px) -> np.ndarray:
    """Distorted pixels (N, 2) to the pixels a distortion-free camera with the same K would see:
    undistort image references with this before :func:`fit_ground_homography` when a camera
    file is known."""
    n = camera.undistort_points(np.asarray(uv_px, dtype=float).reshape(-1, 2))
    return n * [camera.fx, camera.fy] + [camera.cx, camera.cy]
