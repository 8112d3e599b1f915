"""Synthetic corner sets with known truth for the projection-uncertainty checks (tests and
bench/calibrate_uncertainty.py): a full grid of board points seen whole in every view, exact
projections plus Gaussian corner noise, and the true projection error of a solve."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from support.calibration_views import ViewSpec, board_pose, standard_specs
from vlcli.camera import CameraModel


@dataclass(frozen=True)
class GridSet:
    camera: CameraModel  # the truth
    points_board_m: np.ndarray  # (N, 3), x fastest (mrcal's corner order)
    corners_px: list[np.ndarray]  # per view (N, 2), noised
    R_cam_board: list[np.ndarray]  # the true poses
    t_cam_board_m: list[np.ndarray]
    nx: int
    ny: int
    spacing_m: float


    def board(self):
        """The chessboard whose inner corners the grid is."""
        from vlcli.pad.board import make_board

        return make_board("chessboard", f"{self.nx + 1}x{self.ny + 1}",
                          f"{self.spacing_m * 1000:g}mm")

    def views(self) -> list:
        from vlcli.calibration.views import BoardView

        ids = np.arange(len(self.points_board_m))
        return [BoardView(f"view{i:02d}.png", self.camera.size, ids, c, self.points_board_m)
                for i, c in enumerate(self.corners_px)]


def grid_points(nx: int, ny: int, spacing_m: float) -> np.ndarray:
    """A chessboard's inner corners as vl numbers them (Board.corners_board_m)."""
    return np.array([[(i + 1) * spacing_m, (j + 1) * spacing_m, 0.0]
                     for j in range(ny) for i in range(nx)])


def grid_set(camera: CameraModel, views: int = 12, noise_px: float = 0.3, seed: int = 0,
             distance_m: float = 0.4, nx: int = 10, ny: int = 7, spacing_m: float = 0.03,
             specs: list[ViewSpec] | None = None, margin_px: float = 3.0) -> GridSet:
    """``views`` views of an ``nx`` x ``ny`` grid, each moved toward the image centre until the
    whole grid is ``margin_px`` inside the image."""
    rng = np.random.default_rng(seed)
    pts = grid_points(nx, ny, spacing_m)
    w, h = (nx + 1) * spacing_m, (ny + 1) * spacing_m  # the board's outline
    target = np.column_stack([pts[:, 0] - w / 2, h / 2 - pts[:, 1], -pts[:, 2]])
    corners, Rs, ts = [], [], []
    for spec in specs or standard_specs(views, distance_m, seed):
        for step in np.linspace(0.0, 1.0, 21):
            moved = replace(spec, u=spec.u + (0.5 - spec.u) * step,
                            v=spec.v + (0.5 - spec.v) * step)
            pose = board_pose(camera, moved)
            px = camera.project(pose.pad_to_cam(target))
            if (np.all(px >= margin_px) and np.all(px[:, 0] <= camera.width_px - 1 - margin_px)
                    and np.all(px[:, 1] <= camera.height_px - 1 - margin_px)):
                break
        # board frame -> camera frame: p_cam = R p_board + t, from the target frame's pose
        origin = pose.pad_to_cam(np.array([[-w / 2, h / 2, 0.0]]))[0]
        axes = pose.pad_to_cam(np.array([[1 - w / 2, h / 2, 0.0], [-w / 2, h / 2 - 1, 0.0],
                                         [-w / 2, h / 2, -1.0]])) - origin
        Rs.append(axes.T)
        ts.append(origin)
        corners.append(px + rng.normal(0.0, noise_px, px.shape))
    return GridSet(camera, pts, corners, Rs, ts, nx, ny, spacing_m)


def true_error_px(solved: CameraModel, rvecs, tvecs, truth: GridSet, pixels: np.ndarray,
                  distance_m: float | None) -> np.ndarray:
    """(G, 2): where the solve puts the world point truly seen at each pixel, minus the pixel.
    The point is fixed in the boards' frames; the solve's camera frame is the mean over views
    of where its board poses put it (the reference frame the uncertainty is stated in)."""
    import cv2

    q = np.asarray(pixels, dtype=float)
    xy = truth.camera.undistort_points(q)
    v = np.column_stack([xy, np.ones(len(xy))])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    total = np.zeros_like(v)
    for R_true, t_true, r, t in zip(truth.R_cam_board, truth.t_cam_board_m, rvecs, tvecs):
        R_est, _ = cv2.Rodrigues(np.asarray(r, dtype=float).reshape(3, 1))
        if distance_m is None:
            total += (v @ R_true) @ R_est.T
        else:
            total += ((v * distance_m - t_true) @ R_true) @ R_est.T + np.ravel(t)
    return solved.project(total / len(rvecs)) - q
