"""Camera models: image size, intrinsics and lens distortion (pinhole or fisheye)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

PINHOLE = "pinhole"
FISHEYE = "fisheye"

# distortion_model names as ROS writes them, and the model each means
ROS_MODELS = {"plumb_bob": PINHOLE, "rational_polynomial": PINHOLE, "equidistant": FISHEYE,
              "fisheye": FISHEYE, "none": PINHOLE, "": PINHOLE}


@dataclass(frozen=True)
class CameraModel:
    """A calibrated camera. Distortion coefficients follow OpenCV: (k1, k2, p1, p2[, k3[, ...]])
    for pinhole, (k1, k2, k3, k4) for fisheye."""

    width_px: int
    height_px: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = ()
    model: str = PINHOLE
    name: str = "camera"
    metadata: dict = field(default_factory=dict, compare=False)  # board, rms, views, ...

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:
        n = 4 if self.model == FISHEYE else max(5, len(self.distortion))
        d = np.zeros(n)
        d[: len(self.distortion)] = self.distortion
        return d

    @property
    def size(self) -> tuple[int, int]:
        return self.width_px, self.height_px

    @property
    def ros_distortion_model(self) -> str:
        if self.model == FISHEYE:
            return "equidistant"
        return "rational_polynomial" if len(self.distortion) > 5 else "plumb_bob"

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) to distorted pixel coordinates (N, 2)."""
        import cv2

        pts = np.asarray(points_cam, dtype=np.float64).reshape(-1, 1, 3)
        zero = np.zeros(3)
        if self.model == FISHEYE:
            out, _ = cv2.fisheye.projectPoints(pts, zero, zero, self.K, self.D)
        else:
            out, _ = cv2.projectPoints(pts, zero, zero, self.K, self.D)
        return out.reshape(-1, 2)

    def undistort_points(self, pixels: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) to normalised image coordinates (N, 2) (x/z, y/z)."""
        import cv2

        pts = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if self.model == FISHEYE:
            out = cv2.fisheye.undistortPoints(pts, self.K, self.D)
        else:
            # OpenCV's default is 5 fixed iterations: 0.4 px off at the corners of a wide lens.
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
            out = cv2.undistortPoints(pts, self.K, self.D, R=np.eye(3), P=np.eye(3),
                                      criteria=criteria)
        return out.reshape(-1, 2)

    def scaled(self, width_px: int, height_px: int) -> "CameraModel":
        """The same lens at another resolution (same field of view)."""
        sx, sy = width_px / self.width_px, height_px / self.height_px
        return CameraModel(width_px, height_px, self.fx * sx, self.fy * sy,
                           (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5,
                           self.distortion, self.model, self.name, dict(self.metadata))
