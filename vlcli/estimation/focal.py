"""The focal length a ground homography implies, and whether the view lets it be known at all.

With square pixels and the principal point known, ``K^-1 H`` must be a rotation's first two
columns and a translation: ``r1.r2 = 0`` and ``|r1| = |r2|``. Both are linear in ``w = 1/f^2``
and both are proportional to the perspective in the view (the homography's third row, the
tilt's sine): a camera looking straight down satisfies them for *every* focal length, and
near it ``w`` is a small number divided by another. So the focal length is accepted only when
``w`` stands well clear of its own noise: its standard deviation (the corner noise through the
least-squares homography and these constraints, first order, together with the uncertainty of
the assumed principal point, ``PRINCIPAL_POINT_SIGMA`` of the image diagonal, to which ``f`` is
most sensitive near straight down) must be at most ``MAX_FOCAL_SIGMA`` of ``f``. Everything
uncalibrated in vl (the ``planar`` estimator and ``vl locate --points``' variable-altitude
mode) takes its focal length from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.errors import VlError
from vlcli.estimation.homography import homography_jacobian

MAX_FOCAL_SIGMA = 0.10  # largest accepted standard deviation of f, relative to f
# How far a real lens's principal point lies from the image centre (1 sigma, per axis, of the
# image diagonal): seed 002's is 30 and 37 px off at 1280x720, 2-2.5 %.
PRINCIPAL_POINT_SIGMA = 0.02
_STEP = 1e-7  # relative step on the homography's entries for central differences


class FocalUnobservable(VlError):
    """The view shows too little perspective for its focal length (and so its height)."""


def homography_covariance(H_ground_to_image: np.ndarray, world_xy_m: np.ndarray,
                          sigma_px) -> np.ndarray:
    """(8, 8) covariance of the homography's entries (row-major, ``H[2, 2] = 1``) fitted by
    least squares to image points with per-point noise ``sigma_px`` (scalar or (N,)), per axis."""
    H = H_ground_to_image / H_ground_to_image[2, 2]
    _, J = homography_jacobian(H, np.asarray(world_xy_m, dtype=float))
    inv = np.linalg.pinv(J.T @ J)
    s2 = np.repeat(np.broadcast_to(np.asarray(sigma_px, dtype=float) ** 2, (len(J) // 2,)), 2)
    return inv @ ((J * s2[:, None]).T @ J) @ inv  # unweighted least squares, sandwich


def inverse_focal_squared(H_ground_to_image: np.ndarray, principal_point_px) -> float:
    """``w = 1/f^2`` from both constraints together, by least squares (may be <= 0 or nan when
    the view has no perspective)."""
    cx, cy = principal_point_px
    Hc = np.array([[1.0, 0.0, -cx], [0.0, 1.0, -cy], [0.0, 0.0, 1.0]]) @ H_ground_to_image
    h1, h2 = Hc[:, 0] / np.linalg.norm(Hc), Hc[:, 1] / np.linalg.norm(Hc)
    a = np.array([h1[0] * h2[0] + h1[1] * h2[1], h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2])
    b = np.array([h1[2] * h2[2], h1[2] ** 2 - h2[2] ** 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(-(a @ b) / (a @ a))


def propagate(fn, H_ground_to_image: np.ndarray,
              cov_h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``fn(H)`` (a vector) and its first-order covariance under ``cov_h`` (central differences
    on the eight free entries of ``H``)."""
    H = H_ground_to_image / H_ground_to_image[2, 2]
    h = H.ravel()
    value = np.atleast_1d(np.asarray(fn(H), dtype=float))
    G = np.zeros((len(value), 8))
    for k in range(8):
        step = _STEP * max(abs(h[k]), 1e-3)
        out = []
        for sign in (1.0, -1.0):
            hk = h.copy()
            hk[k] += sign * step
            out.append(np.atleast_1d(np.asarray(fn(hk.reshape(3, 3)), dtype=float)))
        G[:, k] = (out[0] - out[1]) / (2 * step)
    return value, G @ cov_h @ G.T


@dataclass(frozen=True)
class Focal:
    """A focal length estimated from a homography, and how well the view determines it."""

    f_px: float  # nan when w <= 0
    sigma_rel: float  # standard deviation of f over f (first order), inf when not observable
    w: float  # 1 / f^2
    sigma_w: float

    @property
    def observable(self) -> bool:
        return bool(math.isfinite(self.f_px) and self.sigma_rel <= MAX_FOCAL_SIGMA)

    def reason(self, remedy: str) -> str:
        if math.isfinite(self.f_px):
            what = (f"f = {self.f_px:.0f} px +- {100 * self.sigma_rel:.0f} % (1 sigma; at most "
                    f"{100 * MAX_FOCAL_SIGMA:g} % is accepted)")
        else:
            what = "no positive focal length fits it"
        return (f"the focal length is not observable from this view ({what}): it shows too "
                f"little perspective, as when looking almost straight down; {remedy}")


def principal_point_sigma_px(image_size_px) -> float:
    return PRINCIPAL_POINT_SIGMA * math.hypot(*image_size_px)


def estimate_focal(H_ground_to_image: np.ndarray, cov_h: np.ndarray, principal_point_px,
                   principal_point_sigma_px: float = 0.0) -> Focal:
    """The focal length (pixels) of ``H_ground_to_image`` and its relative standard deviation
    from the homography's covariance and the principal point's (isotropic) uncertainty."""
    (w,), var = propagate(lambda H: inverse_focal_squared(H, principal_point_px),
                          H_ground_to_image, cov_h)
    cx, cy = principal_point_px
    step = 1e-3
    dw = [(inverse_focal_squared(H_ground_to_image, (cx + step * ex, cy + step * ey))
           - inverse_focal_squared(H_ground_to_image, (cx - step * ex, cy - step * ey)))
          / (2 * step) for ex, ey in ((1, 0), (0, 1))]
    var_pp = principal_point_sigma_px**2 * (dw[0] ** 2 + dw[1] ** 2)
    sigma_w = math.sqrt(max(float(var[0, 0]) + var_pp, 0.0))
    if not (math.isfinite(w) and w > 0 and math.isfinite(sigma_w)):
        return Focal(math.nan, math.inf, w, sigma_w)
    return Focal(1.0 / math.sqrt(w), sigma_w / (2.0 * w), w, sigma_w)


def require_focal(focal: Focal, remedy: str) -> float:
    """``focal.f_px``, or :class:`FocalUnobservable` saying why and what to give instead."""
    if not focal.observable:
        raise FocalUnobservable(focal.reason(remedy))
    return focal.f_px


def focal_from_fov_px(fov_deg: float, width_px: int) -> float:
    """The focal length (pixels) of a distortion-free camera ``width_px`` wide whose horizontal
    field of view is ``fov_deg``."""
    return 0.5 * width_px / math.tan(math.radians(fov_deg) / 2.0)
