"""Shared scenes for the estimator tests: seed 002's camera, the aruco-8 pad, exact truth."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from vlcli.camera.file import load_camera
from vlcli.geometry import CameraPose
from vlcli.pad.resolve import resolve_pad
from vlcli.types import Detection


@pytest.fixture(scope="session")
def pad():
    return resolve_pad("aruco-8")


@pytest.fixture(scope="session")
def camera():
    return load_camera("seed-002")


def projected_detections(pad, camera, pose: CameraPose, sigma_px: float = 0.0, seed: int = 0,
                         ids=None) -> list[Detection]:
    """Detections straight from the exact projection of every marker wholly in view (only
    those of ``ids`` if given), with seeded Gaussian corner noise."""
    from vlcli.synth.render import project

    rng = np.random.default_rng(seed)
    out = []
    for m in pad.markers:
        if ids is not None and m.id not in ids:
            continue
        points = m.corners_pad_m()
        if np.any(pose.pad_to_cam(points)[:, 2] <= 0):
            continue
        px = project(points, camera, pose)
        inside = px.min() >= 0 and px[:, 0].max() <= camera.width_px - 1 \
            and px[:, 1].max() <= camera.height_px - 1
        cam_pts = pose.pad_to_cam(points)
        # beyond the field of view the distortion polynomial can fold points back inside
        seen = np.allclose(camera.undistort_points(px), cam_pts[:, :2] / cam_pts[:, 2:3],
                           atol=1e-6)
        if not (inside and seen):
            continue
        out.append(Detection(m.id, px + rng.normal(0.0, sigma_px, px.shape), points, m.size_m,
                             "aruco", m.dictionary))
    return out


@functools.lru_cache(maxsize=16)
def _rendered(pad, camera, R_key, t_key, noise_sigma, blur_px, seed):
    import cv2

    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    pose = CameraPose(np.array(R_key).reshape(3, 3), np.array(t_key))
    image = render(PlanarTarget.from_pad(pad), camera, pose)
    if blur_px:
        image = cv2.GaussianBlur(image, (0, 0), blur_px)
    image = image + np.random.default_rng(seed).normal(0.0, noise_sigma, image.shape)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def rendered(pad, camera, pose: CameraPose, noise_sigma: float = 3.0, blur_px: float = 1.0,
             seed: int = 0) -> np.ndarray:
    """The exact render of the pad from ``pose``, blurred and noised as bench/locate.py does."""
    return _rendered(pad, camera, tuple(pose.R_pad_cam.ravel()), tuple(pose.t_pad_cam_m),
                     noise_sigma, blur_px, seed)


def detect(pad, image) -> list[Detection]:
    """The pad's markers in ``image`` (vlcli.detection.aruco: OpenCV + nested markers)."""
    from vlcli.detection.aruco import detect_pad_markers

    return [Detection(h.marker.id, h.corners_px, h.marker.corners_pad_m(), h.marker.size_m,
                      "aruco", h.marker.dictionary) for h in detect_pad_markers(image, pad)]


def estimator(name, pad, camera, **kwargs):
    from vlcli import plugins

    return plugins.registry().get("estimators", name).factory(pad, camera, **kwargs)


class Scenes:
    """The helpers above, handed to tests as one fixture (tests are imported by path)."""

    projected = staticmethod(projected_detections)
    rendered = staticmethod(rendered)
    detect = staticmethod(detect)
    estimator = staticmethod(estimator)


@pytest.fixture
def scenes():
    return Scenes
