"""A plain verdict on a calibration and what to do to make it better."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.calibration.robust import Calibration

GOOD, USABLE, POOR = "good", "usable", "poor"
RECOMMENDED_VIEWS = 10
TILTED_DEG = 20.0  # a view counts as tilted beyond this angle between board and image plane
CORNER_CELL = 0.25  # the image corners: this fraction of width and height from each corner
# Projection uncertainty (px, worst direction, 95th percentile over the image, the worst of the
# distances evaluated) a good and a usable calibration stay within.
GOOD_P95_PX, USABLE_P95_PX = 0.5, 2.0
CORNER_ADVICE_PX = 1.0  # advise more views at an image corner less certain than this
# A distortion term is not determined when its standard deviation is over half its value and
# over this much (unitless): the views cannot tell it from the other terms (issue 20: a
# rational model's k2 = 20.6 +- 17). Beyond WILD it has run wild whatever its sigma (a rational
# model's numerator and denominator cancelling).
UNDETERMINED_STD, WILD = 0.5, 100.0
EDGE_BAND = 0.15  # a band this fraction of the image wide along each edge should have corners
DENSITY_CELLS = (16, 12)  # the density map's cells across and down


@dataclass(frozen=True)
class Quality:
    verdict: str
    advice: tuple[str, ...]
    tilts_deg: tuple[float, ...]  # per used view: angle between board and image plane
    corner_cells_seen: tuple[str, ...]  # which image corners have board corners in them
    coverage: float  # fraction of a 10x10 grid over the image with any corner in it
    undetermined: tuple[str, ...] = ()  # distortion terms the views do not determine
    edges_missing: tuple[str, ...] = ()  # image edges with no corner within EDGE_BAND
    density: np.ndarray | None = None  # corners per cell, DENSITY_CELLS, rows down the image


def edge_gaps(u: np.ndarray, v: np.ndarray) -> list[str]:
    """The image edges (left, right, top, bottom) no corner came within ``EDGE_BAND`` of;
    ``u``, ``v`` the corners as fractions of the width and height."""
    near = {"left": u < EDGE_BAND, "right": u > 1 - EDGE_BAND, "top": v < EDGE_BAND,
            "bottom": v > 1 - EDGE_BAND}
    return [edge for edge, inside in near.items() if not inside.any()]


def density_map(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cols, rows = DENSITY_CELLS
    out = np.zeros((rows, cols), dtype=int)
    np.add.at(out, (np.clip((v * rows).astype(int), 0, rows - 1),
                    np.clip((u * cols).astype(int), 0, cols - 1)), 1)
    return out


def board_tilt_deg(rvec: np.ndarray) -> float:
    """Angle between the board plane and the image plane for an OpenCV board-to-camera rvec."""
    import cv2

    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))
    return math.degrees(math.acos(min(1.0, abs(float(R[2, 2])))))


def undetermined_terms(values: dict[str, float], std: dict[str, float]) -> list[str]:
    """The distortion terms (by name) the solve did not pin down or that ran wild."""
    out = []
    for name, value in values.items():
        sigma = std.get(name, 0.0)
        if abs(value) > WILD or (sigma > 0.5 * abs(value) and sigma > UNDETERMINED_STD):
            out.append(name)
    return out


def assess(calibration: Calibration, uncertainty=(), crossval=None) -> Quality:
    """The verdict from the RMS, the parameters' sigmas, the views taken and (given the
    :class:`vlcli.calibration.uncertainty.Summary` list and the
    :class:`vlcli.calibration.crossval.CrossValidation`) the projection uncertainty and how
    well two halves of the views agree."""
    solution = calibration.solution
    camera = solution.camera
    w, h = camera.width_px, camera.height_px
    corners = np.concatenate([v.corners_px for v in calibration.views])
    u, v = corners[:, 0] / w, corners[:, 1] / h
    cells = {"top-left": (u < CORNER_CELL) & (v < CORNER_CELL),
             "top-right": (u > 1 - CORNER_CELL) & (v < CORNER_CELL),
             "bottom-left": (u < CORNER_CELL) & (v > 1 - CORNER_CELL),
             "bottom-right": (u > 1 - CORNER_CELL) & (v > 1 - CORNER_CELL)}
    seen = tuple(name for name, inside in cells.items() if inside.any())
    grid = np.zeros((10, 10), dtype=bool)
    grid[np.clip((v * 10).astype(int), 0, 9), np.clip((u * 10).astype(int), 0, 9)] = True
    coverage = float(grid.mean())
    tilts = tuple(board_tilt_deg(r) for r in solution.rvecs)

    advice = []
    n = len(calibration.views)
    if n < RECOMMENDED_VIEWS:
        advice.append(f"only {n} views were used: take {RECOMMENDED_VIEWS}-20")
    gaps = edge_gaps(u, v)
    for edge in gaps:
        advice.append(f"no corner within {EDGE_BAND:.0%} of the {edge} edge: add views with "
                      "the board there")
    missing = [name for name in cells if name not in seen]
    if missing:
        advice.append(f"few views near the image corners ({', '.join(missing)} not covered): "
                      "distortion is worst there")
    elif coverage < 0.5:
        advice.append(f"the board covered {coverage:.0%} of the image: move it into the "
                      "empty parts")
    tilted = sum(t > TILTED_DEG for t in tilts)
    if tilted < min(3, n):
        advice.append(f"tilt the board more: {tilted} of {n} views are tilted over "
                      f"{TILTED_DEG:g} degrees; turn it 30-45 degrees toward each side")
    f_rel = max(solution.std["fx"] / camera.fx, solution.std["fy"] / camera.fy)
    if f_rel > 0.005:
        advice.append(f"the focal length is uncertain (±{f_rel:.1%}): more tilted views "
                      "at several distances pin it down")
    c_rel = max(solution.std["cx"] / w, solution.std["cy"] / h)
    if c_rel > 0.01:
        advice.append(f"the image centre is uncertain (±{c_rel:.1%} of the image): show the "
                      "board tilted in all parts of the image")
    distortion_names = [n for n in solution.std if n not in ("fx", "fy", "cx", "cy")]
    values = dict(zip(distortion_names, camera.distortion))
    undetermined = undetermined_terms(values, solution.std)
    if undetermined:
        shown = ", ".join(f"{n} = {values[n]:.3g} ± {solution.std[n]:.2g}" for n in undetermined)
        advice.append(f"not determined by these views: {shown}; use a leaner --model "
                      "(pinhole) or add tilted views reaching the image edges")
    p95 = max((u.p95_px for u in uncertainty), default=0.0)
    if uncertainty:
        from vlcli.calibration.uncertainty import CORNER_NAMES

        corners = np.max([u.corners_px for u in uncertainty], axis=0)
        weak = [(name, float(v)) for name, v in zip(CORNER_NAMES, corners)
                if v > CORNER_ADVICE_PX]
        if weak:
            shown = ", ".join(f"{name} {v:.2g} px" for name, v in weak)
            advice.append(f"the model is uncertain at the image corners ({shown}): add views "
                          "with the board there")
        if p95 > GOOD_P95_PX:
            advice.append(f"the projection uncertainty is {p95:.2g} px over 5 % of the image: "
                          "more views, tilted, at several distances")
    too_lean = crossval is not None and crossval.too_lean
    if too_lean:
        advice.append(crossval.advice())
    rms = solution.rms_px
    if rms > 1.0:
        advice.append(f"corners are found {rms:.2f} px from where the model puts them: blurred "
                      "or moving shots, a board that is not flat, or the wrong --model")

    if undetermined or too_lean:
        verdict = POOR
    elif rms <= 0.5 and f_rel <= 0.005 and c_rel <= 0.01 and n >= RECOMMENDED_VIEWS \
            and not missing and p95 <= GOOD_P95_PX:
        verdict = GOOD
    elif rms <= 1.0 and f_rel <= 0.02 and c_rel <= 0.03 and p95 <= USABLE_P95_PX:
        verdict = USABLE
    else:
        verdict = POOR
    return Quality(verdict, tuple(advice), tilts, seen, coverage, tuple(undetermined),
                   tuple(gaps), density_map(u, v))
