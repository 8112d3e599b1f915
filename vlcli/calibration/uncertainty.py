"""Projection uncertainty of a calibration, as mrcal computes it.

The solve estimates the intrinsics and every view's board pose together; its parameter
covariance is ``sigma^2 (J'J)^-1`` over all of them (``J`` the Jacobian of every corner's
residual, ``sigma`` the per-axis corner noise estimated from the residuals). What a user cares
about is not a parameter's sigma but where a *fixed world point* lands in the image when the
solve is perturbed. A point seen at pixel ``q`` at a distance ``d`` is fixed in the boards'
frames (the only physical frames of a calibration); a perturbed solve moves the boards, and so
the camera frame with them. Following mrcal's "mean-frames" reasoning, the point's perturbed
camera-frame position is the mean over views of ``T_cam_board_i' * p_board_i``, projected with
the perturbed intrinsics. Linearised, that gives the 2x2 covariance of the projection at every
pixel; the figure reported is the standard deviation in the worst direction (the larger
eigenvalue), as ``mrcal-show-projection-uncertainty`` shows it. At infinity only the boards'
rotations matter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.camera import FISHEYE, CameraModel

CORNER_INSET_PX = 10  # the image corners are evaluated this far in from both edges
GRID_STEP_PX = 20.0  # the evaluation grid's spacing, at most
P95 = 95.0
CORNER_NAMES = ("top-left", "top-right", "bottom-left", "bottom-right")


@dataclass(frozen=True)
class Bundle:
    """A calibration linearised at its solution: what projection uncertainty is computed from."""

    camera: CameraModel
    rvecs: tuple[np.ndarray, ...]  # board-to-camera, per view
    tvecs: tuple[np.ndarray, ...]
    covariance: np.ndarray  # (P, P): intrinsics first, then 6 per view (rvec, tvec)
    sigma_px: float  # the corner noise per axis, from the residuals
    n_intrinsics: int


def project_with_jacobians(camera: CameraModel, points: np.ndarray, rvec, tvec,
                           distortion: np.ndarray | None = None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels (N, 2) of board points (N, 3) and the Jacobians (2N, p) and (2N, 6) of the rows
    x0, y0, x1, ... with respect to the intrinsics (fx, fy, cx, cy, distortion...) and the
    pose (rvec, tvec)."""
    import cv2

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 1, 3)
    r = np.asarray(rvec, dtype=np.float64).reshape(3, 1)
    t = np.asarray(tvec, dtype=np.float64).reshape(3, 1)
    D = np.asarray(camera.distortion if distortion is None else distortion, dtype=np.float64)
    if camera.model == FISHEYE:
        px, jac = cv2.fisheye.projectPoints(pts, r, t, camera.K, D.reshape(-1)[:4])
        jac = np.asarray(jac)
        return px.reshape(-1, 2), jac[:, :8], jac[:, 8:14]
    px, jac = cv2.projectPoints(pts, r, t, camera.K, D)
    jac = np.asarray(jac)
    return px.reshape(-1, 2), jac[:, 6:10 + D.size], jac[:, :6]


def linearise(camera: CameraModel, points_board_m: list[np.ndarray],
              corners_px: list[np.ndarray], rvecs, tvecs,
              sigma_px: float | None = None, extra: list[np.ndarray] | None = None,
              fixed: tuple[int, ...] = ()) -> Bundle:
    """The full covariance of a solve's intrinsics and view poses. ``sigma_px`` None: the
    per-axis corner noise from the residuals, ``sqrt(RSS / (2N - P))``. ``extra``: per view,
    the (2n, k) Jacobian of parameters the views share besides the camera (a board's warp);
    they join the covariance last, and the projection's uncertainty is then marginal over
    them. ``fixed``: indices of intrinsics held fixed in the solve (no variance)."""
    n_views = len(points_board_m)
    blocks, residuals = [], []
    for obj, img, r, t in zip(points_board_m, corners_px, rvecs, tvecs):
        px, Ji, Je = project_with_jacobians(camera, obj, r, t)
        blocks.append((Ji, Je))
        residuals.append((px - np.asarray(img, dtype=float).reshape(-1, 2)).ravel())
    p = blocks[0][0].shape[1]
    k = 0 if extra is None else extra[0].shape[1]
    P = p + 6 * n_views + k
    JtJ = np.zeros((P, P))
    for i, (Ji, Je) in enumerate(blocks):
        e = slice(p + 6 * i, p + 6 * i + 6)
        JtJ[:p, :p] += Ji.T @ Ji
        JtJ[:p, e] = Ji.T @ Je
        JtJ[e, :p] = Je.T @ Ji
        JtJ[e, e] = Je.T @ Je
        if k:
            Jx, w = extra[i], slice(P - k, P)
            JtJ[w, w] += Jx.T @ Jx
            JtJ[w, :p] += Jx.T @ Ji
            JtJ[:p, w] += Ji.T @ Jx
            JtJ[w, e] = Jx.T @ Je
            JtJ[e, w] = Je.T @ Jx
    free = np.ones(P, dtype=bool)
    free[list(fixed)] = False  # terms held at 0 are no part of the covariance
    if sigma_px is None:
        total = np.concatenate(residuals)
        sigma_px = float(np.sqrt(total @ total / max(1, total.size - int(free.sum()))))
    JtJ = JtJ[np.ix_(free, free)]
    # scaled to a unit diagonal (fx's column and k3's differ by orders of magnitude) and
    # inverted; a singular problem (a direction no view constrains) falls back to the
    # pseudo-inverse, which leaves that direction out
    scale = 1.0 / np.sqrt(np.maximum(np.diag(JtJ), 1e-300))
    normal = JtJ * np.outer(scale, scale)
    try:
        inverse = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        inverse = np.linalg.pinv(normal, rcond=1e-15, hermitian=True)
    covariance = np.zeros((P, P))
    covariance[np.ix_(free, free)] = sigma_px**2 * inverse * np.outer(scale, scale)
    return Bundle(camera, tuple(np.ravel(r).astype(float) for r in rvecs),
                  tuple(np.ravel(t).astype(float) for t in tvecs), covariance, sigma_px, p)


def projection_covariance(bundle: Bundle, pixels: np.ndarray,
                          distance_m: float | None = None) -> np.ndarray:
    """(G, 2, 2): the covariance of where the world point seen at each pixel (G, 2) at
    ``distance_m`` along its ray (None: at infinity) projects through the perturbed solve."""
    import cv2

    camera = bundle.camera
    q = np.asarray(pixels, dtype=float).reshape(-1, 2)
    xy = camera.undistort_points(q)
    v = np.column_stack([xy, np.ones(len(xy))])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    p_cam = v if distance_m is None else v * distance_m
    _, dq_dintr, dq_dpose = project_with_jacobians(camera, p_cam, np.zeros(3), np.zeros(3))
    G = len(q)
    dq_dintr = dq_dintr.reshape(G, 2, -1)
    dq_dp = dq_dpose[:, 3:].reshape(G, 2, 3)  # d/dt at the identity pose = d/dp_cam
    n_views = len(bundle.rvecs)
    p = bundle.n_intrinsics
    dq_db = np.zeros((G, 2, p + 6 * n_views))
    dq_db[:, :, :p] = dq_dintr
    for i, (r, t) in enumerate(zip(bundle.rvecs, bundle.tvecs)):
        R, dR_dr = cv2.Rodrigues(r.reshape(3, 1))
        dR = np.asarray(dR_dr).reshape(3, 3, 3)  # [k, a, b] = dR[a, b] / dr_k
        if distance_m is None:
            p_board = v @ R  # R' v: directions carry no translation
        else:
            p_board = (p_cam - t) @ R
        dp_dr = np.einsum("kab,gb->gak", dR, p_board) / n_views
        col = p + 6 * i
        dq_db[:, :, col:col + 3] = dq_dp @ dp_dr
        if distance_m is not None:
            dq_db[:, :, col + 3:col + 6] = dq_dp / n_views
    P = dq_db.shape[2]  # any shared board parameters (last) are marginalised out
    return np.einsum("gip,pq,gjq->gij", dq_db, bundle.covariance[:P, :P], dq_db, optimize=True)


def worst_direction_px(covariance: np.ndarray) -> np.ndarray:
    """The standard deviation along the major axis of each 2x2 covariance (G, 2, 2)."""
    a, b, c = covariance[:, 0, 0], covariance[:, 0, 1], covariance[:, 1, 1]
    mean = (a + c) / 2
    return np.sqrt(np.maximum(mean + np.sqrt(((a - c) / 2) ** 2 + b * b), 0.0))


def image_grid(width_px: int, height_px: int, step_px: float = GRID_STEP_PX,
               inset_px: float = CORNER_INSET_PX) -> tuple[np.ndarray, np.ndarray]:
    """Grid abscissae and ordinates spanning the image from ``inset_px`` in from each edge."""
    def axis(n: int) -> np.ndarray:
        lo, hi = inset_px, n - 1 - inset_px
        return np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) / step_px)) + 1))

    return axis(width_px), axis(height_px)


@dataclass(frozen=True)
class Summary:
    """Projection uncertainty at one distance: px, worst direction."""

    at_m: float | None  # None: at infinity
    center_px: float
    worst_corner_px: float
    p95_px: float
    xs: np.ndarray  # the map's grid
    ys: np.ndarray
    map_px: np.ndarray  # (len(ys), len(xs))
    corners_px: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # as CORNER_NAMES

    def as_json(self) -> dict:
        def px(value: float) -> float | None:  # JSON has no NaN: an unbounded value is null
            return round(value, 6) if np.isfinite(value) else None

        return {"at_m": self.at_m, "center": px(self.center_px),
                "worst_corner": px(self.worst_corner_px), "p95": px(self.p95_px)}


def summarise(bundle: Bundle, distance_m: float | None = None,
              step_px: float = GRID_STEP_PX) -> Summary:
    """The map over the image and its figures: the centre, the worst of the four corners
    ``CORNER_INSET_PX`` in from the edges, the 95th percentile over the grid."""
    cam = bundle.camera
    w, h = cam.width_px, cam.height_px
    xs, ys = image_grid(w, h, step_px)
    gx, gy = np.meshgrid(xs, ys)
    special = np.array([[(w - 1) / 2, (h - 1) / 2], [xs[0], ys[0]], [xs[-1], ys[0]],
                        [xs[0], ys[-1]], [xs[-1], ys[-1]]])
    pixels = np.vstack([special, np.column_stack([gx.ravel(), gy.ravel()])])
    sigma = worst_direction_px(projection_covariance(bundle, pixels, distance_m))
    grid = sigma[5:].reshape(gy.shape)
    return Summary(distance_m, float(sigma[0]), float(sigma[1:5].max()),
                   float(np.percentile(grid, P95)), xs, ys, grid,
                   tuple(float(v) for v in sigma[1:5]))


DEFAULT_AT_M = (1.0, 10.0)  # the landing range; infinity is always added
GRID_COLS, GRID_ROWS = 17, 13  # the camera file's map (vlcli.camera.uncertainty)


def of_calibration(calibration, points_board_m=None, extra=None) -> Bundle:
    """The bundle of a :class:`vlcli.calibration.robust.Calibration`'s solution; with a board
    warp, its warped points and Jacobian (:func:`vlcli.calibration.warp.warp_columns`)."""
    solution = calibration.solution
    views = calibration.views
    points = points_board_m or [v.points_board_m for v in views]
    names = list(solution.std)
    fixed = tuple(names.index(n) for n in solution.fixed if n in names)
    return linearise(solution.camera, points, [v.corners_px for v in views], solution.rvecs,
                     solution.tvecs, extra=extra, fixed=fixed)


def summaries(bundle: Bundle, at_m=DEFAULT_AT_M) -> list[Summary]:
    """One :class:`Summary` per distance in ``at_m``, then at infinity."""
    return [summarise(bundle, d) for d in (*at_m, None)]


def landing_grid(bundle: Bundle, at_m=DEFAULT_AT_M, cols: int = GRID_COLS,
                 rows: int = GRID_ROWS) -> np.ndarray:
    """(rows, cols): the worst over ``at_m`` and infinity at the camera file's grid nodes."""
    from vlcli.camera.uncertainty import grid_nodes

    cam = bundle.camera
    nodes = grid_nodes(cam.width_px, cam.height_px, cols, rows)
    worst = np.zeros(len(nodes))
    for d in (*at_m, None):
        worst = np.maximum(worst, worst_direction_px(projection_covariance(bundle, nodes, d)))
    return worst.reshape(rows, cols)
