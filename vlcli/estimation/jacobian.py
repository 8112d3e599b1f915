"""How pixels move with the camera pose: Jacobians, covariances and the Cramer-Rao bound.

The pose is perturbed in the pad frame: the camera centre ``C`` by ``dC`` (metres) and its
orientation by a rotation vector ``dtheta`` (radians), ``R_pad_cam <- exp([dtheta]x) R_pad_cam``.
That is the parametrisation of :attr:`vlcli.types.PoseEstimate.covariance` (position first).
"""

from __future__ import annotations

import math

import numpy as np

from vlcli.camera import FISHEYE, CameraModel
from vlcli.geometry import CameraPose


def _matmul3(A, B):
    (a, b, c), (d, e, f), (g, h, i) = A
    (p, q, r), (s, t, u), (v, w, x) = B
    return [[a * p + b * s + c * v, a * q + b * t + c * w, a * r + b * u + c * x],
            [d * p + e * s + f * v, d * q + e * t + f * w, d * r + e * u + f * x],
            [g * p + h * s + i * v, g * q + h * t + i * w, g * r + h * u + i * x]]


def opencv_to_pad(pose: CameraPose, rvec) -> np.ndarray:
    """d(rvec, tvec)/d(dC, dtheta) (6, 6): OpenCV's pose parameters against the pad-frame
    perturbation. With R_cam_pad = R_pad_cam' and tvec = -R_cam_pad C: dtvec/dC = -R_cam_pad,
    dtvec/dtheta = -R_cam_pad [C]x; the rotation is perturbed on the left by
    -R_cam_pad dtheta, which moves rvec by SO(3)'s inverse left Jacobian
    ``I - [phi]x / 2 + c [phi]x^2``. Plain Python: 3x3 blocks are cheaper so on the hot path."""
    Rc = pose.R_pad_cam.T.tolist()  # R_cam_pad
    px, py, pz = np.ravel(rvec).tolist()
    theta = math.sqrt(px * px + py * py + pz * pz)
    c = 1.0 / 12.0 if theta < 1e-6 else \
        1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    S = [[0.0, -pz, py], [pz, 0.0, -px], [-py, px, 0.0]]
    S2 = _matmul3(S, S)
    Jl_inv = [[(1.0 if i == j else 0.0) - 0.5 * S[i][j] + c * S2[i][j] for j in range(3)]
              for i in range(3)]
    cx, cy, cz = pose.t_pad_cam_m.tolist()
    C = [[0.0, -cz, cy], [cz, 0.0, -cx], [-cy, cx, 0.0]]
    top = _matmul3(Jl_inv, Rc)
    bottom = _matmul3(Rc, C)
    M = [[0.0, 0.0, 0.0] + [-v for v in top[i]] for i in range(3)]
    M += [[-v for v in Rc[i]] + [-v for v in bottom[i]] for i in range(3)]
    return np.array(M)


def project_with_jacobian(camera: CameraModel, pose: CameraPose, points_pad: np.ndarray,
                          rvec=None, tvec=None):
    """OpenCV's projection of pad points (distorted pixels, (N, 2)) with its Jacobian with
    respect to OpenCV's (rvec, tvec), (2N, 6). ``rvec``/``tvec`` may be passed when known."""
    import cv2

    if rvec is None or tvec is None:
        rvec, tvec = pose.rvec_tvec
    pts = np.asarray(points_pad, dtype=np.float64).reshape(-1, 1, 3)
    rvec = np.asarray(rvec, dtype=np.float64).reshape(3, 1)
    tvec = np.asarray(tvec, dtype=np.float64).reshape(3, 1)
    K, D = camera.cv_arrays[:2]
    if camera.model == FISHEYE:
        px, jac = cv2.fisheye.projectPoints(pts, rvec, tvec, K, D)
        J = jac[:, 8:14]
    else:
        px, jac = cv2.projectPoints(pts, rvec, tvec, K, D)
        J = jac[:, :6]
    return px.reshape(-1, 2), J


def pixel_jacobian(camera: CameraModel, pose: CameraPose, points_pad: np.ndarray,
                   rvec=None, tvec=None):
    """Projected pixels (N, 2) of pad points and d(pixels)/d(dC, dtheta) as (2N, 6)."""
    if rvec is None or tvec is None:
        rvec, tvec = pose.rvec_tvec
    px, J = project_with_jacobian(camera, pose, points_pad, rvec, tvec)
    return px, J @ opencv_to_pad(pose, rvec)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector (radians) of a rotation matrix."""
    import cv2

    return cv2.Rodrigues(np.asarray(R, dtype=float))[0].ravel()


def information(J: np.ndarray, sigma_px) -> np.ndarray:
    """Fisher information J^T W J for independent pixel noise of std ``sigma_px`` (a number,
    or one value per image point)."""
    w = 1.0 / np.repeat(np.broadcast_to(np.asarray(sigma_px, dtype=float), (len(J) // 2,)), 2) ** 2
    return (J * w[:, None]).T @ J


def covariance(J: np.ndarray, sigma_px) -> np.ndarray:
    """First-order (6, 6) pose covariance of a least-squares fit: the inverse information.
    Directions the points do not constrain get a pseudo-inverse (zero), never a crash."""
    info = information(J, sigma_px)
    try:
        return np.linalg.inv(info)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(info)


def cramer_rao_position(camera: CameraModel, pose: CameraPose, points_pad: np.ndarray,
                        sigma_px) -> np.ndarray:
    """The Cramer-Rao bound (3, 3) on the camera position from these points under i.i.d.
    Gaussian corner noise ``sigma_px``: the position block of the inverse Fisher information."""
    _, J = pixel_jacobian(camera, pose, points_pad)
    return covariance(J, sigma_px)[:3, :3]
