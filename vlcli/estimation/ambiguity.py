"""The planar two-fold ambiguity: choosing between IPPE's two poses by evidence, not by luck.

A small planar target seen nearly square-on fits two poses almost equally well (the tilt
mirrored about the line of sight). The choice is a likelihood-ratio test that adds up every
piece of evidence at hand, each as ``2 ln(L_chosen / L_other)``:

- the points' own reprojection errors: ``(RSS_other - RSS_best) / sigma^2``;
- each reference direction of "down" in the camera frame (the autopilot's attitude; the pose
  of all the other markers together): ``(angle_other^2 - angle_best^2) / (sigma_ref^2 +
  sigma_candidate^2)``.

The choice is *resolved* when the total reaches :data:`DECISIVE` (odds of 1000 to 1); below
that it is reported as unresolved in the estimate's notes, with the error ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.estimation.attitude import down_cam_of
from vlcli.estimation.refine import Candidate

DECISIVE = 2.0 * math.log(1000.0)


@dataclass(frozen=True)
class Reference:
    """A measured direction of pad -z (down) in the camera frame and its uncertainty."""

    down_cam: np.ndarray
    sigma_rad: float
    source: str  # "attitude" | "other markers"


@dataclass(frozen=True)
class Choice:
    best: Candidate
    other: Candidate | None
    evidence: float  # 2 ln(likelihood ratio), best against other; inf when unique
    resolved_by: str  # "unique" | "reprojection" | "attitude" | "other markers" | "unresolved"

    @property
    def error_ratio(self) -> float:
        """RMS reprojection error of the rejected pose over that of the chosen one."""
        if self.other is None:
            return math.inf
        return self.other.rms_px / max(self.best.rms_px, 1e-12)

    def note(self, what: str) -> str | None:
        if self.resolved_by in ("unique", "reprojection"):
            return None
        if self.resolved_by == "unresolved":
            return (f"planar ambiguity unresolved for {what}: the two poses fit alike (error "
                    f"ratio {self.error_ratio:.2f}, odds {math.exp(self.evidence / 2):.3g}:1); "
                    "kept the better-fitting one")
        return f"planar ambiguity of {what} resolved by the {self.resolved_by}"


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))


def resolve(candidates: list[Candidate], n_points: int, sigma_px: float,
            references: tuple[Reference, ...] = (), rotation_sigma_rad: float = 0.0) -> Choice:
    """Pick between IPPE's candidates (each already refined, with its RMS over the same
    ``n_points`` points)."""
    if len(candidates) == 1:
        return Choice(candidates[0], None, math.inf, "unique")
    a, b = sorted(candidates[:2], key=lambda c: c.rms_px)
    terms = {"reprojection": n_points * (b.rms_px**2 - a.rms_px**2) / sigma_px**2}
    if terms["reprojection"] < DECISIVE:
        for ref in references:
            var = ref.sigma_rad**2 + rotation_sigma_rad**2
            ang_a = _angle(down_cam_of(a.pose.R_pad_cam), ref.down_cam)
            ang_b = _angle(down_cam_of(b.pose.R_pad_cam), ref.down_cam)
            terms[ref.source] = terms.get(ref.source, 0.0) + (ang_b**2 - ang_a**2) / var
    total = sum(terms.values())
    best, other = (a, b) if total >= 0 else (b, a)
    evidence = abs(total)
    if evidence < DECISIVE:
        return Choice(best, other, evidence, "unresolved")
    sign = 1.0 if total >= 0 else -1.0
    by = max(terms, key=lambda k: sign * terms[k])
    return Choice(best, other, evidence, by)
