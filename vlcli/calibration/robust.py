"""From detected views to a calibration: unusable views set aside, outlier views rejected.

Rejection is iterative: calibrate, drop the single worst view if its error is far above the
rest (``factor`` times the median and ``margin_px`` above it), calibrate again, until no view
stands out or dropping one more would leave too few.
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
class RejectionRule:
    factor: float = 3.0
    margin_px: float = 0.5

    def limit_px(self, per_view_rms_px: np.ndarray) -> float:
        median = float(np.median(per_view_rms_px))
        return max(self.factor * median, median + self.margin_px)


@dataclass
class Calibration:
    solution: Solution
    views: list[BoardView]  # the views the solution uses, in solution order
    rejected: list[Rejected] = field(default_factory=list)
    limit_px: float | None = None  # the last outlier limit applied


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


def calibrate_views(views: list[BoardView], model: str, *, rule: RejectionRule | None = None
                    ) -> Calibration:
    """Calibrate from usable ``views`` (at least ``MIN_VIEWS[model]``), rejecting outliers
    under ``rule`` (``None``: keep every view)."""
    image_size = views[0].image_size
    current = list(views)
    rejected: list[Rejected] = []
    while True:
        solution = solve([v.points_board_m for v in current], [v.corners_px for v in current],
                         image_size, model)
        if rule is None:
            return Calibration(solution, current, rejected)
        errors = solution.per_view_rms_px
        limit = rule.limit_px(errors)
        worst = int(np.argmax(errors))
        if errors[worst] <= limit or len(current) - 1 < MIN_VIEWS[model]:
            return Calibration(solution, current, rejected, limit)
        median = float(np.median(errors))
        rejected.append(Rejected(current[worst].source, "outlier",
                                 f"reprojection error {errors[worst]:.2f} px, the median "
                                 f"view's is {median:.2f} px (limit {limit:.2f} px)",
                                 float(errors[worst])))
        del current[worst]
