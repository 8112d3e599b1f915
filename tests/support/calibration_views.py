"""Board views rendered by the synthetic camera from known poses, with exact corner truth."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from vlcli.pad.board import Board, make_board
from vlcli.camera import FISHEYE, CameraModel
from vlcli.geometry import CameraPose, rot_x, rot_y, rot_z
from vlcli.synth.effects import add_noise, quantize
from vlcli.synth.render import project, render
from vlcli.synth.target import PlanarTarget, board_points_to_target

# Board axes in the camera frame when it faces the camera squarely, printed side up in the image.
_R_CAM_TARGET_FACING = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class ViewSpec:
    """Where the board is seen: its centre at image fraction (u, v), ``distance_m`` away,
    turned ``tilt_x_deg``/``tilt_y_deg`` out of the image plane and ``roll_deg`` in it."""

    u: float
    v: float
    distance_m: float
    tilt_x_deg: float = 0.0
    tilt_y_deg: float = 0.0
    roll_deg: float = 0.0


def board_pose(camera: CameraModel, spec: ViewSpec) -> CameraPose:
    """The camera pose, in the board target's frame, that shows the board as ``spec`` says."""
    R_cam_target = (rot_x(math.radians(spec.tilt_x_deg)) @ rot_y(math.radians(spec.tilt_y_deg))
                    @ rot_z(math.radians(spec.roll_deg)) @ _R_CAM_TARGET_FACING)
    pixel = np.array([[spec.u * (camera.width_px - 1), spec.v * (camera.height_px - 1)]])
    ray = np.append(camera.undistort_points(pixel)[0], 1.0)
    t_cam_target = spec.distance_m * ray / np.linalg.norm(ray)
    R_pad_cam = R_cam_target.T
    return CameraPose(R_pad_cam, -R_pad_cam @ t_cam_target)


def standard_specs(count: int = 12, distance_m: float = 0.4, seed: int = 0) -> list[ViewSpec]:
    """A calibration set as a careful person takes it: centre and corners of the image,
    tilted 20-45 degrees in turn about both axes, at a few distances."""
    rng = np.random.default_rng(seed)
    places = [(0.5, 0.5), (0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75),
              (0.5, 0.3), (0.5, 0.7), (0.3, 0.5), (0.7, 0.5)]
    specs = []
    for i in range(count):
        u, v = places[i % len(places)]
        u += rng.uniform(-0.05, 0.05)
        v += rng.uniform(-0.05, 0.05)
        tilt = rng.uniform(20, 45) * (1 if i % 2 else -1)
        other = rng.uniform(-15, 15)
        tx, ty = (tilt, other) if (i // 2) % 2 else (other, tilt)
        specs.append(ViewSpec(u, v, distance_m * rng.uniform(0.8, 1.25), tx, ty,
                              rng.uniform(-30, 30)))
    return specs


def keep_in_frame(board: Board, camera: CameraModel, spec: ViewSpec,
                  margin_px: float = 8.0) -> ViewSpec:
    """``spec`` with the board centre moved toward the image centre until the whole board
    (its outer squares included) is in the frame: chessboards must be seen whole."""
    w, h = board.size_m
    outline = np.array([[-w / 2, -h / 2, 0], [w / 2, -h / 2, 0], [w / 2, h / 2, 0],
                        [-w / 2, h / 2, 0]])
    for step in np.linspace(0.0, 1.0, 21):
        moved = replace(spec, u=spec.u + (0.5 - spec.u) * step, v=spec.v + (0.5 - spec.v) * step)
        px = project(outline, camera, board_pose(camera, moved))
        if (np.all(px >= margin_px) and np.all(px[:, 0] <= camera.width_px - 1 - margin_px)
                and np.all(px[:, 1] <= camera.height_px - 1 - margin_px)):
            return moved
    return replace(spec, u=0.5, v=0.5)


def render_view(board: Board, camera: CameraModel, spec: ViewSpec, *, oversample: int = 2,
                noise_grey: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A uint8 image of the board and the exact pixel positions (N, 2) of its inner corners,
    in :meth:`Board.corners_board_m` order."""
    pose = board_pose(camera, spec)
    image = render(PlanarTarget.from_board(board), camera, pose, oversample=oversample)
    if noise_grey > 0:
        image = add_noise(image, np.random.default_rng(seed), noise_grey)
    truth_px = project(board_points_to_target(board, board.corners_board_m()), camera, pose)
    return quantize(image), truth_px


@functools.lru_cache(maxsize=16)
def render_set(board: Board, camera: CameraModel, specs: tuple[ViewSpec, ...], *,
               oversample: int = 3, noise_grey: float = 2.0, seed: int = 0
               ) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """(image, truth_px) for every spec, cached (read-only arrays) so tests can share renders."""
    out = []
    for i, spec in enumerate(specs):
        image, truth = render_view(board, camera, spec, oversample=oversample,
                                   noise_grey=noise_grey, seed=seed * 1000 + i)
        image.setflags(write=False)
        truth.setflags(write=False)
        out.append((image, truth))
    return tuple(out)


@dataclass(frozen=True)
class Scenario:
    """A camera, a board and a set of views of it, as the tests and benchmarks use them."""

    name: str
    camera: CameraModel
    board: Board
    model: str
    specs: tuple[ViewSpec, ...]


def _seed_002_camera() -> CameraModel:
    from vlcli.camera.file import load_camera

    return load_camera("seed-002").scaled(800, 450)


WIDE_CAMERA = CameraModel(800, 600, 520.0, 521.5, 404.2, 297.1,
                          (-0.28, 0.09, 0.001, -0.0005, -0.012), name="wide")
FISHEYE_CAMERA = CameraModel(800, 600, 300.0, 301.0, 401.0, 299.0,
                             (0.05, -0.01, 0.004, -0.001), FISHEYE, name="fisheye")
CHARUCO_BOARD = make_board("charuco", "7x5", "30mm", "22mm", "6x6_250")
CHESSBOARD = make_board("chessboard", "9x6", "25mm")


def scenario(name: str, views: int | None = None, seed: int = 0) -> Scenario:
    """``charuco-seed002``: seed 002's lens at 800x450, ChArUco, plumb bob;
    ``chessboard-wide``: a strongly distorted wide lens, a chessboard seen whole;
    ``charuco-fisheye``: an equidistant fisheye lens, ChArUco."""
    if name == "charuco-seed002":
        camera, board, model, n, distance = _seed_002_camera(), CHARUCO_BOARD, "pinhole", 20, 0.3
    elif name == "chessboard-wide":
        camera, board, model, n, distance = WIDE_CAMERA, CHESSBOARD, "pinhole", 16, 0.35
    elif name == "charuco-fisheye":
        camera, board, model, n, distance = FISHEYE_CAMERA, CHARUCO_BOARD, "fisheye", 20, 0.2
    else:
        raise ValueError(f"unknown scenario {name!r}")
    specs = standard_specs(views or n, distance, seed)
    if board.kind == "chessboard":
        specs = [keep_in_frame(board, camera, s) for s in specs]
    return Scenario(name, camera, board, model, tuple(specs))


def wobble(image: np.ndarray, amplitude_px: float = 3.0, period_px: float = 150.0) -> np.ndarray:
    """``image`` bent by a sine wave in both directions: a view no lens explains (a sagging
    board, a rolling-shutter wobble), the outlier a calibration should reject."""
    import cv2

    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    map_x = xx + amplitude_px * np.sin(2 * np.pi * yy / period_px)
    map_y = yy + amplitude_px * np.sin(2 * np.pi * xx / period_px)
    return cv2.remap(np.ascontiguousarray(image), map_x, map_y, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def distortion_error_px(true: CameraModel, estimated: CameraModel, views) -> float:
    """How far ``estimated``'s distortion moves any corner seen from where ``true``'s puts it,
    with the true intrinsics: the distortion error in pixels where it matters."""
    seen = np.concatenate([v.corners_px for v in views])
    rays = true.undistort_points(seen)
    moved = replace(true, distortion=estimated.distortion).project(
        np.column_stack([rays, np.ones(len(rays))]))
    return float(np.abs(moved - seen).max())
