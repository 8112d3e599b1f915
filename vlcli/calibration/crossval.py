"""Cross-validation, as mrcal suggests it: two independent solves from disjoint halves of the
views (alternate views, so both halves cover the image alike), and the difference of their
projections over the image against what their uncertainties predict.

It is taken where corners were seen (inside their hull), at infinity after the best rotation between the two camera frames
(each solve's frame is its own, as in ``mrcal-show-projection-diff``): pixel ``q`` is
unprojected by solve A, turned by that rotation and projected by solve B. Two solves of a model
that fits the lens differ by about their combined uncertainty; much more than that (a
systematic difference the noise cannot explain) means the model is too lean for the lens.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.calibration.solve import (
    FISHEYE_MODEL,
    MIN_VIEWS,
    PLUMB_BOB,
    RATIONAL,
    CalibrationFailed,
)
from vlcli.calibration.uncertainty import (
    image_grid,
    linearise,
    projection_covariance,
)

# The difference may exceed the prediction by this factor (RMS over the image) before the
# model is called too lean: two solves of a right model differ by about 1x.
TOO_LEAN_RATIO = 2.5
RICHER = {PLUMB_BOB: RATIONAL, RATIONAL: None, FISHEYE_MODEL: None}
STEP_PX = 40.0


@dataclass(frozen=True)
class CrossValidation:
    model: str
    views: tuple[int, int]  # views in each half
    diff_rms_px: float  # |difference| RMS over the image
    diff_p95_px: float
    predicted_rms_px: float  # sqrt(trace(C_a + C_b)) RMS over the image
    ratio: float  # diff_rms / predicted_rms
    too_lean: bool
    richer_model: str | None

    def advice(self) -> str | None:
        if not self.too_lean:
            return None
        head = (f"two halves of the views give projections {self.diff_rms_px:.2g} px apart "
                f"(RMS), {self.ratio:.1f} times what their uncertainty explains: ")
        if self.richer_model:
            return head + (f"the {self.model} model is too lean for this lens; try --model "
                           f"{self.richer_model}")
        return head + (f"half the views do not pin the {self.model} model down: add views, "
                       "or try a leaner --model")

    def as_json(self) -> dict:
        return {"model": self.model, "views": list(self.views), "diff_rms_px": self.diff_rms_px,
                "diff_p95_px": self.diff_p95_px, "predicted_rms_px": self.predicted_rms_px,
                "ratio": self.ratio, "too_lean": self.too_lean,
                "richer_model": self.richer_model}


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """R minimising sum |R a_i - b_i|^2 (Kabsch), a and b (N, 3) unit vectors."""
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def _rays(camera, pixels: np.ndarray) -> np.ndarray:
    xy = camera.undistort_points(pixels)
    v = np.column_stack([xy, np.ones(len(xy))])
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def projection_diff_px(a, b, pixels: np.ndarray) -> np.ndarray:
    """(G, 2): where camera ``b`` puts what camera ``a`` sees at each pixel, minus the pixel,
    the two frames aligned by the best rotation (fitted over ``pixels``)."""
    va, vb = _rays(a, pixels), _rays(b, pixels)
    R = _rotation_between(va, vb)
    return b.project(va @ R.T) - pixels


def observed(pixels: np.ndarray, views) -> np.ndarray:
    """The pixels inside the hull of every corner seen: where the model is meant to hold (as
    mrcal compares models only where both were observed)."""
    import cv2

    corners = np.concatenate([v.corners_px for v in views]).astype(np.float32)
    hull = cv2.convexHull(corners)
    inside = [cv2.pointPolygonTest(hull, (float(x), float(y)), False) >= 0 for x, y in pixels]
    return pixels[np.array(inside, dtype=bool)]


def cross_validate(views, model: str, solve_fn) -> CrossValidation | None:
    """Solve each half (``solve_fn(views, model)`` gives a Solution); None when the halves
    would have too few views."""
    halves = [views[0::2], views[1::2]]
    if min(len(h) for h in halves) < MIN_VIEWS[model]:
        return None
    try:
        solutions = [solve_fn(h, model) for h in halves]
    except CalibrationFailed:  # a half alone is degenerate: nothing to compare
        return None
    cam = solutions[0].camera
    xs, ys = image_grid(cam.width_px, cam.height_px, STEP_PX)
    gx, gy = np.meshgrid(xs, ys)
    q = observed(np.column_stack([gx.ravel(), gy.ravel()]), views)
    if len(q) < 10:
        return None
    diff = projection_diff_px(solutions[0].camera, solutions[1].camera, q)
    length = np.hypot(diff[:, 0], diff[:, 1])
    trace = np.zeros(len(q))
    for half, sol in zip(halves, solutions):
        bundle = linearise(sol.camera, [v.points_board_m for v in half],
                           [v.corners_px for v in half], sol.rvecs, sol.tvecs)
        C = projection_covariance(bundle, q, None)
        trace += C[:, 0, 0] + C[:, 1, 1]
    diff_rms = float(np.sqrt(np.mean(length**2)))
    predicted = float(np.sqrt(np.mean(trace)))
    ratio = diff_rms / max(predicted, 1e-12)
    too_lean = ratio > TOO_LEAN_RATIO
    return CrossValidation(model, (len(halves[0]), len(halves[1])), diff_rms,
                           float(np.percentile(length, 95)), predicted, ratio, too_lean,
                           RICHER[model])
