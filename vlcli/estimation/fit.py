"""One planar pose fit over some markers' corners, shared by ``ippe`` (one marker at a time) and
``joint`` (every corner at once): IPPE's candidates, Levenberg-Marquardt, the planar ambiguity
resolved (:mod:`.ambiguity`), per-marker corner noise (:mod:`.noise`) and the covariance from
the Jacobian at the solution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vlcli.camera import CameraModel
from vlcli.estimation import ambiguity, noise
from vlcli.estimation.attitude import Attitude
from vlcli.estimation.refine import Candidate, evaluated, ippe_candidates, refine_lm, stack
from vlcli.geometry import CameraPose
from vlcli.types import Detection


@dataclass(frozen=True)
class Fit:
    """A solved pose and everything the estimators report about it."""

    pose: CameraPose
    covariance: np.ndarray  # (6, 6), position then rotation vector, pad frame
    rms_px: float  # RMS reprojection error over the points used (distorted pixels)
    sigma_px: list[float]  # corner-noise std per marker (noise model)
    side_px: list[float]  # size of each marker in the image
    choice: ambiguity.Choice
    n_points: int
    residuals_px: np.ndarray | None = None  # (N, 2) projected minus detected, at ``pose``

    @property
    def position_variance_m2(self) -> float:
        return float(np.trace(self.covariance[:3, :3]))

    @property
    def rotation_sigma_rad(self) -> float:
        return math.sqrt(max(float(np.trace(self.covariance[3:, 3:])) / 3.0, 0.0))


def _evaluate(cand: Candidate, corners: np.ndarray, counts: list[int], sides: list[float],
              model_px: list[float] | None = None):
    """Per-marker noise and the sandwich covariance at one refined candidate.

    This runs every frame right after the detector has flushed the caches, where each NumPy
    call costs tens of microseconds: per-marker sums are plain Python and the 6x6 algebra is
    OpenCV's."""
    import cv2

    d = cand.projected_px - corners
    sq = np.einsum("ij,ij->i", d, d).tolist()
    n = len(sq)
    share = (2 * n - 6) / n  # residual degrees of freedom per point
    sigma, row_sd, starts, shared, i = [], [], [], [], 0
    for k, (count, side) in enumerate(zip(counts, sides)):
        model2 = model_px[k] ** 2 if model_px else 0.0
        s = noise.corner_sigma_px(side, sum(sq[i:i + count]), count * share,
                                  math.sqrt((1 - noise.SHARED_FRACTION) * model2))
        sigma.append(s)
        row_sd += [s] * (2 * count)
        starts.append(i)
        shared.append(noise.SHARED_FRACTION * model2)  # the offset its corners share
        i += count
    J = cand.J
    # Unweighted least squares under per-marker noise: (J'J)^-1 J' S J (J'J)^-1.
    ok, inv = cv2.invert(cv2.mulTransposed(J, True), flags=cv2.DECOMP_CHOLESKY)
    if not ok:
        _, inv = cv2.invert(cv2.mulTransposed(J, True), flags=cv2.DECOMP_SVD)
    middle = cv2.mulTransposed(J * np.array(row_sd)[:, None], True)
    if model_px:  # + sum_j b_j G_j' G_j, G_j (2, 6) the sum of marker j's corner rows
        G = np.add.reduceat(J.reshape(n, 2, -1), starts, axis=0)
        middle = middle + np.einsum("m,mai,maj->ij", shared, G, G)
    return inv @ middle @ inv, sigma, math.sqrt(sum(sq) / n)


def _sides(corners: np.ndarray, counts: list[int]) -> list[float]:
    pts = corners.tolist()
    out, i = [], 0
    for count in counts:
        out.append(noise.side_px(pts[i:i + count]))
        i += count
    return out


_HOPELESS = 20.0 * ambiguity.DECISIVE


def _same(a: Candidate, b: Candidate, cov: np.ndarray) -> bool:
    """The two branches ended in one minimum: they differ by far less than the pose's own
    uncertainty (a quarter of a standard deviation)."""
    dR = a.pose.R_pad_cam.T @ b.pose.R_pad_cam
    angle = math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2)))
    d = a.pose.t_pad_cam_m - b.pose.t_pad_cam_m
    shift = math.sqrt(float(d.dot(d)))  # np.linalg.norm's own sum, less its overhead
    return (angle <= 0.25 * math.sqrt(max(np.trace(cov[3:, 3:]), 1e-24))
            and shift <= 0.25 * math.sqrt(max(np.trace(cov[:3, :3]), 1e-24)))


def solve(camera: CameraModel, detections: list[Detection], attitude: Attitude | None = None,
          references: tuple[ambiguity.Reference, ...] = (),
          model_px: list[float] | None = None) -> Fit | None:
    """The pose from the corners of ``detections`` (all coplanar on the pad, >= 4 points).
    ``model_px`` (per detection, px per axis): the camera model's and the pad's parts of the
    noise (:meth:`vlcli.estimation.noise.NoiseModel.model_px`), added to the corner noise of
    the covariance; None: the detector's alone."""
    points, corners = stack(detections)
    if len(points) < 4:
        return None
    counts = [len(d.points_pad_m) for d in detections]
    sides = _sides(corners, counts)
    found = ippe_candidates(camera, points, corners)
    if not found:
        return None
    best = refine_lm(camera, points, corners, found[0])
    cov, sigma, rms = _evaluate(best, corners, counts, sides, model_px)
    pooled = math.sqrt(sum(s * s * c for s, c in zip(sigma, counts)) / len(points))
    candidates = [best]
    if len(found) > 1:
        # The other branch is refined too unless it fits so badly already (odds beyond
        # 10^60 against it, by IPPE's own error figure) that it can only be the same minimum
        # seen from far away.
        other = found[1]
        rss_other = len(points) * other.rms_px**2
        if (rss_other - len(points) * rms**2) / pooled**2 < _HOPELESS:
            # its projections and Jacobian only if it is kept: mostly both branches end in
            # one minimum
            other = refine_lm(camera, points, corners, other, evaluate=False)
            if not _same(best, other, cov):
                candidates.append(evaluated(camera, points, corners, other))
        else:
            candidates.append(other)
    if attitude is not None:
        references = (*references, ambiguity.Reference(attitude.down_cam(), attitude.sigma_rad,
                                                       "attitude"))
    rot_sigma = math.sqrt(max(float(np.trace(cov[3:, 3:])) / 3.0, 0.0))
    choice = ambiguity.resolve(candidates, len(points), pooled, references, rot_sigma)
    if choice.best is not best:
        if choice.best.projected_px is None:  # a branch left unrefined as hopeless, then chosen
            choice = replace(choice, best=refine_lm(camera, points, corners, choice.best))
        if not np.all(np.isfinite(choice.best.projected_px)):
            return None
        cov, sigma, rms = _evaluate(choice.best, corners, counts, sides, model_px)
    if choice.resolved_by == "unresolved":
        cov = cov + _spread(choice.best.pose, choice.other.pose)
    return Fit(choice.best.pose, cov, rms, sigma, sides, choice, len(points),
               choice.best.projected_px - corners)


def _spread(kept: CameraPose, other: CameraPose) -> np.ndarray:
    """``d d'`` for ``d`` the other branch's offset from the kept one (position, then rotation
    vector: the covariance's parametrisation). Added to the kept pose's covariance when the
    ambiguity is unresolved, so that the other pose lies within one standard deviation: the
    reported uncertainty covers both solutions, not only the one kept."""
    from vlcli.estimation.jacobian import rotation_vector

    d = np.concatenate([other.t_pad_cam_m - kept.t_pad_cam_m,
                        rotation_vector(other.R_pad_cam @ kept.R_pad_cam.T)])
    return np.outer(d, d)
