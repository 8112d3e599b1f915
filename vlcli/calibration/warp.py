"""Board warp (``--board-warp``): a board that is not quite flat, as mrcal models it.

Two parameters: the board bows out of its plane by ``w_x (1 - u^2) + w_y (1 - v^2)`` (m, along
the board's z), ``u`` and ``v`` running from -1 to 1 across the board's corners in x and y: a
parabola along each axis, zero at the edges, ``w_x + w_y`` at the centre. The camera and the
views' poses are refined together with the two by Levenberg-Marquardt, from the flat solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.calibration.solve import Solution
from vlcli.calibration.uncertainty import project_with_jacobians
from vlcli.camera import CameraModel

ITERATIONS = 50


@dataclass(frozen=True)
class Warp:
    w_m: tuple[float, float]  # w_x, w_y
    std_m: tuple[float, float]
    extent_m: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)  # see warp_basis

    @property
    def centre_mm(self) -> float:
        """The deflection at the board's centre, mm (along the board's z)."""
        return 1000 * (self.w_m[0] + self.w_m[1])


def warp_basis(points_board_m: np.ndarray, extent_m: tuple[float, float, float, float]
               ) -> np.ndarray:
    """(N, 2): the deflection along z per unit w_x and w_y at each board point; ``extent_m``
    the corners' x min, x max, y min, y max."""
    x0, x1, y0, y1 = extent_m
    u = 2 * (points_board_m[:, 0] - x0) / max(x1 - x0, 1e-12) - 1
    v = 2 * (points_board_m[:, 1] - y0) / max(y1 - y0, 1e-12) - 1
    return np.column_stack([1 - u**2, 1 - v**2])


def warped(points_board_m: np.ndarray, extent_m, w_m) -> np.ndarray:
    out = np.array(points_board_m, dtype=float)
    out[:, 2] += warp_basis(out, extent_m) @ np.asarray(w_m, dtype=float)
    return out


def _camera_of(template: CameraModel, intrinsics: np.ndarray) -> CameraModel:
    fx, fy, cx, cy, *dist = (float(v) for v in intrinsics)
    return CameraModel(template.width_px, template.height_px, fx, fy, cx, cy, tuple(dist),
                       template.model, template.name)


def _residuals_and_jacobian(camera, views, extent, rvecs, tvecs, w):
    """Stacked residuals and the Jacobian over intrinsics, 6 per view, then the warp."""
    import cv2

    p = 4 + len(camera.distortion)
    V = len(views)
    rows, res = [], []
    for i, (view, r, t) in enumerate(zip(views, rvecs, tvecs)):
        pts = warped(view.points_board_m, extent, w)
        px, Ji, Je = project_with_jacobians(camera, pts, r, t)
        R, _ = cv2.Rodrigues(np.asarray(r, dtype=float).reshape(3, 1))
        p_cam = pts @ R.T + np.ravel(t)
        dq_dp = project_with_jacobians(camera, p_cam, np.zeros(3), np.zeros(3))[2][:, 3:]
        n = len(pts)
        dq_dz = np.einsum("nij,j->ni", dq_dp.reshape(n, 2, 3), R[:, 2])  # (n, 2)
        Jw = np.einsum("ni,nk->nik", dq_dz, warp_basis(view.points_board_m, extent))
        J = np.zeros((2 * n, p + 6 * V + 2))
        J[:, :p] = Ji
        J[:, p + 6 * i:p + 6 * i + 6] = Je
        J[:, -2:] = Jw.reshape(2 * n, 2)
        rows.append(J)
        res.append((px - view.corners_px).ravel())
    return np.concatenate(res), np.vstack(rows)


def board_extent(views) -> tuple[float, float, float, float]:
    pts = np.concatenate([v.points_board_m for v in views])
    return (float(pts[:, 0].min()), float(pts[:, 0].max()), float(pts[:, 1].min()),
            float(pts[:, 1].max()))


def refine_with_warp(solution: Solution, views, extent=None) -> tuple[Solution, Warp]:
    """The flat ``solution`` of ``views`` refined with the board's warp."""
    extent = extent or board_extent(views)
    camera = solution.camera
    intr = np.array([camera.fx, camera.fy, camera.cx, camera.cy, *camera.distortion])
    rvecs = [np.array(r, dtype=float) for r in solution.rvecs]
    tvecs = [np.array(t, dtype=float) for t in solution.tvecs]
    w = np.zeros(2)
    p, V = intr.size, len(views)

    def unpack(x):
        return (x[:p], [x[p + 6 * i:p + 6 * i + 3] for i in range(V)],
                [x[p + 6 * i + 3:p + 6 * i + 6] for i in range(V)], x[-2:])

    x = np.concatenate([intr, *[np.concatenate([r, t]) for r, t in zip(rvecs, tvecs)], w])
    res, J = _residuals_and_jacobian(camera, views, extent, rvecs, tvecs, w)
    cost, damping = float(res @ res), 1e-3
    for _ in range(ITERATIONS):
        JtJ, g = J.T @ J, J.T @ res
        step = np.linalg.solve(JtJ + damping * np.diag(np.diag(JtJ)), -g)
        trial = x + step
        ti, tr, tt, tw = unpack(trial)
        cam = _camera_of(camera, ti)
        r2, J2 = _residuals_and_jacobian(cam, views, extent, tr, tt, tw)
        if float(r2 @ r2) < cost:
            improvement = cost - float(r2 @ r2)
            x, res, J, cost, camera = trial, r2, J2, float(r2 @ r2), cam
            damping = max(damping / 10, 1e-9)
            if improvement < 1e-12 * max(cost, 1e-12):
                break
        else:
            damping *= 10
            if damping > 1e8:
                break
    intr, rvecs, tvecs, w = unpack(x)
    dof = max(1, res.size - x.size)
    sigma2 = cost / dof
    cov = sigma2 * np.linalg.pinv(J.T @ J, hermitian=True)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    per_view, start = [], 0
    for view in views:
        n = 2 * view.count
        r = res[start:start + n].reshape(-1, 2)
        per_view.append(float(np.sqrt(np.mean((r**2).sum(1)))))
        start += n
    names = list(solution.std)
    refined = Solution(_camera_of(solution.camera, intr),
                       float(np.sqrt(cost / (res.size / 2))), np.array(per_view),
                       dict(zip(names, (float(v) for v in std[:p]))),
                       [np.array(r) for r in rvecs], [np.array(t) for t in tvecs])
    return refined, Warp((float(w[0]), float(w[1])), (float(std[-2]), float(std[-1])), extent)


def warp_columns(solution: Solution, views, warp: Warp):
    """Per view: the warped board points and the (2n, 2) Jacobian of the corners with
    respect to the warp, at ``solution``."""
    _, J = _residuals_and_jacobian(solution.camera, views, warp.extent_m, solution.rvecs,
                                   solution.tvecs, np.asarray(warp.w_m))
    points, extra, start = [], [], 0
    for view in views:
        n = 2 * view.count
        points.append(warped(view.points_board_m, warp.extent_m, warp.w_m))
        extra.append(J[start:start + n, -2:])
        start += n
    return points, extra
