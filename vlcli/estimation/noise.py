"""The corner-noise model: how far (pixels, per image axis) a detected corner lies from the true
one, per marker.

Two pieces of evidence are combined:

- a prior that depends on the marker's size in the image: the ``aruco`` detector's corners of
  a marker ``side_px`` pixels across lie ``prior_sigma_px(side_px) = hypot(FLOOR_PX,
  SMALL_PX3 / side_px^2)`` from the truth (per axis, RMS). Markers from ~40 px up reach a
  floor of a few hundredths of a pixel; below that the blur rounds the corners over a good
  part of each edge and the error grows fast. The constants were fitted on bench/locate.py's
  "corner error against marker size" table (noise sigma 3, blur 1 px, seed 002's camera);
- the marker's own reprojection residuals after the pose fit.

They are pooled as a scaled-inverse-chi-square update: ``sigma^2 = (PRIOR_DOF * prior^2 +
RSS) / (PRIOR_DOF + dof)``, ``dof`` being the residual degrees of freedom the marker's corners
carry. A marker that fits badly (blur, a corner hit by a glint) thus gets a larger variance than
its size alone would give it; a marker that fits well cannot claim much better than the prior.
"""

from __future__ import annotations

import math


FLOOR_PX = 0.07
SMALL_PX3 = 100.0
PRIOR_DOF = 8.0


def side_px(corners_px) -> float:
    """A polygon's size in the image: the square root of its area (shoelace)."""
    pts = corners_px.tolist() if hasattr(corners_px, "tolist") else list(corners_px)
    area = 0.0
    x0, y0 = pts[-1]
    for x1, y1 in pts:
        area += x0 * y1 - y0 * x1
        x0, y0 = x1, y1
    return math.sqrt(0.5 * abs(area))


def prior_sigma_px(side: float) -> float:
    """The size prior."""
    side = max(float(side), 1.0)
    return math.hypot(FLOOR_PX, SMALL_PX3 / side**2)


def corner_sigma_px(side: float, rss_px2: float, dof: float) -> float:
    """The corner noise std for a marker ``side`` px across whose corners left ``rss_px2``
    (sum of squared residuals, px^2) over ``dof`` residual degrees of freedom."""
    prior = prior_sigma_px(side)
    return math.sqrt((PRIOR_DOF * prior**2 + max(rss_px2, 0.0)) / (PRIOR_DOF + max(dof, 0.0)))
