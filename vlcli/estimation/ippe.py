"""``ippe``: a pose from one marker (seed 002 section 2.2): the homography of its four corners
decomposed (IPPE), refined by Levenberg-Marquardt, the planar ambiguity resolved by evidence
(the corners, the attitude, the other markers). With several markers in view it reports the
single marker whose pose is most certain; :func:`marker_fits` gives every marker's."""

from __future__ import annotations

from dataclasses import dataclass

from vlcli.camera import CameraModel
from vlcli.estimation import fit, require_camera
from vlcli.estimation.ambiguity import Reference
from vlcli.estimation.attitude import Attitude, as_attitude, down_cam_of
from vlcli.pad import Pad
from vlcli.types import Detection, PoseEstimate


@dataclass(frozen=True)
class MarkerFit:
    detection: Detection
    fit: fit.Fit

    def note(self) -> str | None:
        return self.fit.choice.note(f"marker {self.detection.marker_id}")


def marker_fits(camera: CameraModel, detections: list[Detection],
                attitude: Attitude | None = None) -> list[MarkerFit]:
    """One pose per marker. A marker whose two poses its own corners cannot tell apart is
    settled by the attitude and by the pose all the other markers give together."""
    fits = [MarkerFit(d, f) for d in detections
            if (f := fit.solve(camera, [d], attitude)) is not None]
    out = []
    for mf in fits:
        if mf.fit.choice.resolved_by == "unresolved" and len(detections) > 1:
            others = [d for d in detections if d is not mf.detection]
            together = fit.solve(camera, others, attitude)
            if together is not None and together.choice.resolved_by != "unresolved":
                ref = Reference(down_cam_of(together.pose.R_pad_cam),
                                together.rotation_sigma_rad, "other markers")
                again = fit.solve(camera, [mf.detection], attitude, (ref,))
                if again is not None:
                    mf = MarkerFit(mf.detection, again)
        out.append(mf)
    return out


class IppeEstimator:
    name = "ippe"

    def __init__(self, pad: Pad, camera: CameraModel | None) -> None:
        self.pad, self.camera = pad, require_camera(self.name, camera)

    def estimate(self, detections: list[Detection], attitude=None,
                 image_size_px=None) -> PoseEstimate | None:
        fits = marker_fits(self.camera, detections, as_attitude(attitude))
        if not fits:
            return None
        best = min(fits, key=lambda mf: mf.fit.position_variance_m2)
        note = best.note()
        f = best.fit
        return PoseEstimate(f.pose.R_pad_cam, f.pose.t_pad_cam_m, f.covariance,
                            (best.detection.marker_id,), f.rms_px, self.name,
                            (note,) if note else ())
