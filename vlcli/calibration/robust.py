"""From detected views to a calibration: unusable views set aside, outlier views rejected.

Rejection is iterative: calibrate, drop the single worst view if its error is far above the
rest (``factor`` times the median and ``margin_px`` above it), calibrate again, until no view
stands out or dropping one more would leave too few. Then, as mrcal does, single corners: a
corner whose residual is beyond what the corner noise explains (``corner_sigmas`` times the
noise estimated robustly from every residual, a chance of 1 in 10^4 for a Gaussian corner) is
dropped and the solve repeated, a view's worst corner at a time, until none is; a view left
with too few corners goes too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vlcli.calibration.solve import MIN_VIEWS, Solution, solve
from vlcli.calibration.views import MIN_CORNERS, BoardView


@dataclass(frozen=True)
class Rejected:
    source: str
    kind: str  # "no board", "too few corners", "corners on one line", "outlier"
    reason: str
    rms_px: float | None = None  # the view's error when it was rejected as an outlier


@dataclass(frozen=True)
class DroppedCorner:
    source: str
    corner_id: int
    residual_px: float
    limit_px: float
    corner_px: tuple[float, float] = (0.0, 0.0)  # where it was detected


@dataclass(frozen=True)
class RejectionRule:
    factor: float = 3.0
    margin_px: float = 0.5
    corner_sigmas: float = 4.29  # sqrt of chi-square(2 dof) at 1 - 1e-4
    corner_floor_px: float = 0.25  # never drop a corner closer than this
    corner_passes: int = 20

    def limit_px(self, per_view_rms_px: np.ndarray) -> float:
        median = float(np.median(per_view_rms_px))
        return max(self.factor * median, median + self.margin_px)


@dataclass
class Calibration:
    solution: Solution
    views: list[BoardView]  # the views the solution uses, in solution order
    rejected: list[Rejected] = field(default_factory=list)
    limit_px: float | None = None  # the last outlier limit applied
    dropped: list[DroppedCorner] = field(default_factory=list)
    corner_limit_px: float | None = None  # the last corner limit applied


def usable_views(views: list[BoardView]) -> tuple[list[BoardView], list[Rejected]]:
    """Views with enough corners, not all on one line; the rest with the reason."""
    kept, rejected = [], []
    for view in views:
        if view.count == 0:
            rejected.append(Rejected(view.source, "no board", "no board found"))
        elif view.count < MIN_CORNERS:
            rejected.append(Rejected(view.source, "too few corners",
                                     f"only {view.count} corners (at least {MIN_CORNERS} needed)"))
        elif _collinear(view.points_board_m):
            rejected.append(Rejected(view.source, "corners on one line",
                                     "the corners found lie on one line"))
        else:
            kept.append(view)
    return kept, rejected


def _collinear(points_board_m: np.ndarray) -> bool:
    xy = points_board_m[:, :2] - points_board_m[:, :2].mean(axis=0)
    singular = np.linalg.svd(xy, compute_uv=False)
    return singular[1] < 1e-6 * max(singular[0], 1e-12)


def calibrate_views(views: list[BoardView], model: str, *, rule: RejectionRule | None = None,
                    fixed: tuple[str, ...] = ()) -> Calibration:
    """Calibrate from usable ``views`` (at least ``MIN_VIEWS[model]``), rejecting outlier views
    and then outlier corners under ``rule`` (``None``: keep every view and corner)."""
    image_size = views[0].image_size
    current = list(views)
    rejected: list[Rejected] = []
    dropped: list[DroppedCorner] = []
    corner_limit = None
    passes = 0
    while True:
        solution = solve([v.points_board_m for v in current], [v.corners_px for v in current],
                         image_size, model, fixed)
        if rule is None:
            return Calibration(solution, current, rejected)
        errors = solution.per_view_rms_px
        limit = rule.limit_px(errors)
        worst = int(np.argmax(errors))
        if errors[worst] > limit and len(current) - 1 >= MIN_VIEWS[model]:
            median = float(np.median(errors))
            rejected.append(Rejected(current[worst].source, "outlier",
                                     f"reprojection error {errors[worst]:.2f} px, the median "
                                     f"view's is {median:.2f} px (limit {limit:.2f} px)",
                                     float(errors[worst])))
            del current[worst]
            continue
        if passes < rule.corner_passes:
            passes += 1
            kept, newly, corner_limit = _drop_corners(solution, current, rule)
            if newly and len([v for v in kept if v is not None]) >= MIN_VIEWS[model]:
                dropped.extend(newly)
                for view, was in zip(kept, current):
                    if view is None:
                        rejected.append(Rejected(was.source, "outlier",
                                                 "too few corners left after dropping those "
                                                 "that fit badly", None))
                current = [v for v in kept if v is not None]
                continue
        return Calibration(solution, current, rejected, limit, dropped, corner_limit)


def _drop_corners(solution: Solution, views: list[BoardView], rule: RejectionRule):
    """The views without their outlier corners (None for a view left with too few), the
    corners dropped, and the limit (px, residual length)."""
    from vlcli.calibration.uncertainty import project_with_jacobians

    residuals = []
    for view, r, t in zip(views, solution.rvecs, solution.tvecs):
        px = project_with_jacobians(solution.camera, view.points_board_m, r, t)[0]
        residuals.append(px - view.corners_px)
    components = np.abs(np.concatenate(residuals).ravel())
    sigma = 1.4826 * float(np.median(components))  # robust: the outliers do not inflate it
    limit = max(rule.corner_sigmas * sigma, rule.corner_floor_px)
    kept, dropped = [], []
    for view, res in zip(views, residuals):
        length = np.hypot(res[:, 0], res[:, 1])
        # only a view's worst corner per pass: an outlier pulls its view's pose, and so its
        # neighbours' residuals, until it is gone
        worst = int(np.argmax(length))
        bad = np.zeros(len(length), dtype=bool)
        bad[worst] = length[worst] > limit
        if not bad.any():
            kept.append(view)
            continue
        dropped.extend(DroppedCorner(view.source, int(i), float(e), limit, (float(x), float(y)))
                       for i, e, (x, y) in zip(view.ids[bad], length[bad], view.corners_px[bad]))
        keep = ~bad
        kept.append(None if keep.sum() < MIN_CORNERS else
                    BoardView(view.source, view.image_size, view.ids[keep],
                              view.corners_px[keep], view.points_board_m[keep], view.markers,
                              view.foreign_ids))
    return kept, dropped, limit
