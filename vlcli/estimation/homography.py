"""The ground-to-image homography fitted to point pairs, and its Jacobian: what both the
uncalibrated positioning (:mod:`.planar`) and the focal length's uncertainty (:mod:`.focal`)
are built on."""

from __future__ import annotations

import numpy as np


def _normaliser(p: np.ndarray) -> np.ndarray:
    c = p.mean(axis=0)
    scale = np.sqrt(2.0) / max(float(np.mean(np.linalg.norm(p - c, axis=1))), 1e-300)
    return np.array([[scale, 0.0, -scale * c[0]], [0.0, scale, -scale * c[1]], [0.0, 0.0, 1.0]])


def homography_jacobian(H_gi: np.ndarray, world: np.ndarray):
    """Image points (N, 2) of ground points under ``H_gi`` (H[2, 2] = 1) and their derivatives
    (2N, 8) with respect to its other eight entries, row-major."""
    h = H_gi.ravel()
    X, Y = world[:, 0], world[:, 1]
    w = h[6] * X + h[7] * Y + 1.0
    u, v = (h[0] * X + h[1] * Y + h[2]) / w, (h[3] * X + h[4] * Y + h[5]) / w
    J = np.zeros((2 * len(X), 8))
    J[0::2, 0:3] = np.column_stack([X, Y, np.ones_like(X)]) / w[:, None]
    J[1::2, 3:6] = J[0::2, 0:3]
    J[0::2, 6:8] = -np.column_stack([X, Y]) * (u / w)[:, None]
    J[1::2, 6:8] = -np.column_stack([X, Y]) * (v / w)[:, None]
    return np.column_stack([u, v]), J


def ground_to_image_homography(world: np.ndarray, image: np.ndarray,
                               iterations: int = 20) -> np.ndarray:
    """The DLT of the seeds (eq. 10-11 of seed 002, on Hartley-normalised points), then
    Gauss-Newton on the image distances (the image points are the measured ones)."""
    Tw, Ti = _normaliser(world), _normaliser(image)
    w = np.column_stack([world, np.ones(len(world))]) @ Tw.T
    i = np.column_stack([image, np.ones(len(image))]) @ Ti.T
    A = np.zeros((2 * len(w), 9))
    A[0::2, 0:3] = w
    A[0::2, 6:9] = -i[:, 0:1] * w
    A[1::2, 3:6] = w
    A[1::2, 6:9] = -i[:, 1:2] * w
    # The null vector is the last right singular vector: a thin SVD of 4 points' 8 x 9 system
    # leaves it out, so that one needs the full one (more points: thin, as cheap as it gets).
    H = np.linalg.inv(Ti) @ np.linalg.svd(A, full_matrices=len(A) < 9)[2][-1].reshape(3, 3) @ Tw
    H = H / H[2, 2]
    projected, J = homography_jacobian(H, world)
    cost = float(np.sum((projected - image) ** 2))
    for _ in range(iterations):
        step = np.linalg.lstsq(J, (image - projected).ravel(), rcond=None)[0]
        trial = H + np.append(step, 0.0).reshape(3, 3)
        p_trial, J_trial = homography_jacobian(trial, world)
        c_trial = float(np.sum((p_trial - image) ** 2))
        if not c_trial < cost:
            break
        done = cost - c_trial <= 1e-12 * cost + 1e-30
        H, projected, J, cost = trial, p_trial, J_trial, c_trial
        if done:
            break
    return H
