"""Camera models: image size, intrinsics and lens distortion (pinhole or fisheye)."""

from __future__ import annotations

import dataclasses
import functools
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
    for pinhole, (k1, k2, k3, k4) for fisheye.

    ``width_px`` and ``height_px`` are None for a camera file that gives no image size
    (OpenCV's sample files); :func:`with_image_size` takes it from the first image."""

    width_px: int | None
    height_px: int | None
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
    def size(self) -> tuple[int, int] | None:
        return (self.width_px, self.height_px) if self.size_known else None

    @property
    def size_known(self) -> bool:
        return self.width_px is not None and self.height_px is not None

    def with_size(self, width_px: int, height_px: int) -> "CameraModel":
        """The same camera, its image size now known (intrinsics unchanged)."""
        return dataclasses.replace(self, width_px=int(width_px), height_px=int(height_px),
                                   metadata=dict(self.metadata))

    @property
    def ros_distortion_model(self) -> str:
        if self.model == FISHEYE:
            return "equidistant"
        return "rational_polynomial" if len(self.distortion) > 5 else "plumb_bob"

    @functools.cached_property
    def cv_arrays(self) -> tuple:
        """K, D, a zero vector, the identity (read-only) and undistortPoints' criteria: what
        OpenCV's projections take, several times a frame (:meth:`project`,
        :meth:`undistort_points`, the estimators), built once (the model is frozen, so they
        never go stale; :attr:`K` and :attr:`D` stay fresh arrays a caller may change)."""
        import cv2

        arrays = (self.K, self.D, np.zeros(3), np.eye(3))
        for a in arrays:
            a.setflags(write=False)
        # OpenCV's default is 5 fixed iterations: 0.4 px off at the corners of a wide lens.
        return arrays + ((cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12),)

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) to distorted pixel coordinates (N, 2)."""
        import cv2

        pts = np.asarray(points_cam, dtype=np.float64).reshape(-1, 1, 3)
        K, D, zero, _, _ = self.cv_arrays
        if self.model == FISHEYE:
            out, _ = cv2.fisheye.projectPoints(pts, zero, zero, K, D)
        else:
            out, _ = cv2.projectPoints(pts, zero, zero, K, D)
        return out.reshape(-1, 2)

    def undistort_points(self, pixels: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) to normalised image coordinates (N, 2) (x/z, y/z)."""
        import cv2

        pts = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        K, D, _, eye, criteria = self.cv_arrays
        if self.model == FISHEYE:
            out = cv2.fisheye.undistortPoints(pts, K, D)
        else:
            out = cv2.undistortPoints(pts, K, D, R=eye, P=eye, criteria=criteria)
        return out.reshape(-1, 2)

    def scaled(self, width_px: int, height_px: int) -> "CameraModel":
        """The same lens at another resolution (same field of view)."""
        if not self.size_known:
            from vlcli.errors import InputError

            raise InputError("the camera file gives no image size, so it cannot be scaled to "
                             f"{width_px}x{height_px}: give image_width and image_height",
                             source=self.name)
        sx, sy = width_px / self.width_px, height_px / self.height_px
        return CameraModel(width_px, height_px, self.fx * sx, self.fy * sy,
                           (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5,
                           self.distortion, self.model, self.name, dict(self.metadata))


def with_image_size(camera: CameraModel, size_px: tuple[int, int], where: str,
                    label: str | None = None) -> tuple[CameraModel, str | None]:
    """``camera`` with an image size: its own, or, when its file gives none, ``size_px`` (the
    size of the first image or frame, named by ``where``) and a note saying so."""
    if camera.size_known:
        return camera, None
    w, h = int(size_px[0]), int(size_px[1])
    note = (f"the camera file {label or camera.name} gives no image size: taking {w}x{h} px "
            f"from {where}")
    return camera.with_size(w, h), note
