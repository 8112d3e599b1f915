"""``joint``: one PnP over every corner of every detected marker, refined by Levenberg-Marquardt,
its covariance from the Jacobian under the whole noise model: the detector's corner noise, the
camera model's own error and the pad's as-built tolerance (:class:`vlcli.estimation.noise.
NoiseModel`; beyond the seeds; the most accurate of vl's estimators)."""

from __future__ import annotations

from vlcli.camera import CameraModel
from vlcli.estimation import fit, noise, require_camera
from vlcli.estimation.attitude import as_attitude
from vlcli.pad import Pad
from vlcli.types import Detection, PoseEstimate


class JointEstimator:
    name = "joint"

    def __init__(self, pad: Pad, camera: CameraModel | None) -> None:
        self.pad, self.camera = pad, require_camera(self.name, camera)
        self.noise = noise.NoiseModel(self.camera, pad)

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px=None) -> PoseEstimate | None:
        if not detections:
            return None
        result = fit.solve(self.camera, detections, as_attitude(attitude),
                           model_px=self.noise.model_px(detections, image_size_px))
        if result is None:
            return None
        ids = tuple(d.marker_id for d in detections)
        note = result.choice.note("markers " + ", ".join(map(str, ids)))
        return PoseEstimate(result.pose.R_pad_cam, result.pose.t_pad_cam_m, result.covariance,
                            ids, result.rms_px, self.name, (note,) if note else (),
                            result.residuals_px)
