"""Rendered frames with exact ground truth for the detector tests."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vlcli.camera.file import load_camera
from vlcli.geometry import CameraPose
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.render import project, render
from vlcli.synth.target import PlanarTarget


@functools.cache
def camera(width_px: int = 640, height_px: int = 360):
    """Seed 002's camera, at a smaller size to keep renders quick."""
    cam = load_camera("seed-002")
    return cam if (width_px, height_px) == cam.size else cam.scaled(width_px, height_px)


def frame(pad, cam, pose: CameraPose, *, noise: float = 0.0, blur_px: float = 0.0, seed: int = 0,
          mode: str = "exact") -> np.ndarray:
    """An 8-bit render of ``pad``, optionally blurred (Gaussian sigma px) and noised.
    ``mode="area"``: area-sampled, as a sensor integrates (4x4 samples a pixel, averaged)."""
    import cv2

    k = 4 if mode == "area" else 3
    image = render(PlanarTarget.from_pad(pad), cam, pose, oversample=k,
                   mode="fast" if mode == "area" else mode)
    if blur_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_px)
    if noise > 0:
        image = image + np.random.default_rng(seed).normal(0.0, noise, image.shape)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def corner_errors_px(detection, cam, pose) -> np.ndarray:
    """Distance of each detected point from its exact image position."""
    truth = project(detection.points_pad_m, cam, pose)
    return np.linalg.norm(np.asarray(detection.corners_px) - truth, axis=1)


def whole_in_view(marker, cam, pose, border_px: float = 4.0) -> bool:
    """The marker and a one-cell margin lie inside the image, in front of the camera."""
    outline = np.column_stack([marker.outline_pad_m(marker.cell_m), np.zeros(4)])
    in_cam = pose.pad_to_cam(outline)
    if np.any(in_cam[:, 2] <= 0):
        return False
    px = project(outline, cam, pose)
    # the lens polynomial can fold far-off points back into the image: check the round trip
    if np.abs(cam.undistort_points(px) - in_cam[:, :2] / in_cam[:, 2:]).max() > 1e-6:
        return False
    return bool(px.min() >= border_px and px[:, 0].max() <= cam.width_px - 1 - border_px
                and px[:, 1].max() <= cam.height_px - 1 - border_px)


@pytest.fixture(scope="session")
def aruco8():
    return resolve_pad("aruco-8")


class _Synth:
    camera = staticmethod(camera)
    frame = staticmethod(frame)
    corner_errors_px = staticmethod(corner_errors_px)
    whole_in_view = staticmethod(whole_in_view)


@pytest.fixture(scope="session")
def synth():
    """The helpers above (test modules cannot import this conftest under importlib mode)."""
    return _Synth
