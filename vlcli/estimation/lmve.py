"""``lmve``: seed 002's fusion of per-marker poses (section 2.3, eq. 13-17).

Each detected marker gives its own pose (:func:`vlcli.estimation.ippe.marker_fits`). They are
averaged with the linear-minimum-variance weights of eq. 16, ``w_i = (1/Var_i) / sum_j
(1/Var_j)``, where ``Var_i`` is a stated model, not a constant: the trace of the marker's
first-order position covariance ``sigma_i^2 [(J_i' J_i)^-1]_pos``. ``J_i`` is the Jacobian of
its four corners' pixels with respect to the pose, so the variance grows as the marker shrinks
in the image (for a marker seen square-on, about ``sigma_i^2 d_i^2 / L_i^2`` with ``L_i`` its
side in pixels and ``d_i`` its distance); ``sigma_i`` is the corner noise of
:mod:`vlcli.estimation.noise`, from the marker's size in pixels and its reprojection error.
Rotations are averaged the same way (their own variances), as the weighted chordal mean.
The reported covariance is that of the weighted mean of independent estimates,
``sum_i W_i C_i W_i'``; its position trace is eq. 17's MSE_min when the ``C_i`` are isotropic.
"""

from __future__ import annotations

import numpy as np

from vlcli.camera import CameraModel
from vlcli.estimation import require_camera
from vlcli.estimation.attitude import as_attitude
from vlcli.estimation.ippe import marker_fits
from vlcli.estimation.refine import reprojection_rms_px, stack
from vlcli.geometry import CameraPose
from vlcli.pad import Pad
from vlcli.types import Detection, PoseEstimate


def weights(variances) -> np.ndarray:
    """Eq. 16: inverse-variance weights summing to one."""
    inv = 1.0 / np.asarray(variances, dtype=float)
    return inv / inv.sum()


def mean_rotation(rotations, w) -> np.ndarray:
    """The weighted chordal L2 mean of rotation matrices."""
    M = np.einsum("i,ijk->jk", np.asarray(w, dtype=float), np.asarray(rotations))
    u, _, vt = np.linalg.svd(M)
    return u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt


class LmveEstimator:
    name = "lmve"

    def __init__(self, pad: Pad, camera: CameraModel | None) -> None:
        self.pad, self.camera = pad, require_camera(self.name, camera)

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px=None) -> PoseEstimate | None:
        fits = marker_fits(self.camera, detections, as_attitude(attitude))
        if not fits:
            return None
        covs = [mf.fit.covariance for mf in fits]
        w_pos = weights([np.trace(c[:3, :3]) for c in covs])
        w_rot = weights([np.trace(c[3:, 3:]) for c in covs])
        t = np.einsum("i,ij->j", w_pos, [mf.fit.pose.t_pad_cam_m for mf in fits])
        R = mean_rotation([mf.fit.pose.R_pad_cam for mf in fits], w_rot)
        cov = np.zeros((6, 6))
        for wp, wr, c in zip(w_pos, w_rot, covs):
            W = np.diag([wp] * 3 + [wr] * 3)
            cov += W @ c @ W.T
        pose = CameraPose(R, t)
        used = [mf.detection for mf in fits]
        points, corners = stack(used)
        notes = tuple(n for mf in fits if (n := mf.note()))
        return PoseEstimate(R, t, cov, tuple(d.marker_id for d in used),
                            reprojection_rms_px(self.camera, pose, points, corners), self.name,
                            notes)
