"""The calibration's projection uncertainty over the image, as a camera file keeps it.

``vl calibrate`` writes ``projection_sigma_grid`` under ``vl:``: ``"COLSxROWS v v v ..."``, the
projection uncertainty (px, worst direction, the worst of the landing distances evaluated) at
COLS x ROWS nodes spread evenly from the image's top-left pixel to its bottom-right one, row by
row. Any pixel's value is interpolated bilinearly between the nodes. The noise model adds it at
the pixels a marker occupies (vlcli/estimation/noise.py), so a pad seen where the calibration
is poor gets the larger sigma it deserves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GRID_FIELD = "projection_sigma_grid"
SCALAR_FIELD = "projection_sigma_px"
MAX_SIGMA_PX = 50.0  # a calibration error beyond this is not a calibration


@dataclass(frozen=True)
class ProjectionGrid:
    width_px: int
    height_px: int
    values_px: np.ndarray  # (rows, cols)

    def at(self, pixels) -> np.ndarray:
        """The interpolated sigma (px) at each pixel (N, 2), clamped to the image."""
        p = np.asarray(pixels, dtype=float).reshape(-1, 2)
        rows, cols = self.values_px.shape
        gx = np.clip(p[:, 0] / max(self.width_px - 1, 1), 0, 1) * (cols - 1)
        gy = np.clip(p[:, 1] / max(self.height_px - 1, 1), 0, 1) * (rows - 1)
        x0 = np.minimum(gx.astype(int), cols - 2)
        y0 = np.minimum(gy.astype(int), rows - 2)
        fx, fy = gx - x0, gy - y0
        v = self.values_px
        top = v[y0, x0] * (1 - fx) + v[y0, x0 + 1] * fx
        bottom = v[y0 + 1, x0] * (1 - fx) + v[y0 + 1, x0 + 1] * fx
        return top * (1 - fy) + bottom * fy


def grid_nodes(width_px: int, height_px: int, cols: int, rows: int) -> np.ndarray:
    """The nodes' pixels (rows * cols, 2), row by row."""
    xs = np.linspace(0, width_px - 1, cols)
    ys = np.linspace(0, height_px - 1, rows)
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def format_grid(values_px: np.ndarray) -> str:
    rows, cols = values_px.shape
    # an undetermined model's uncertainty can be unbounded (or not a number where it cannot
    # unproject): the most a camera file states
    clipped = np.clip(np.nan_to_num(values_px, nan=MAX_SIGMA_PX, posinf=MAX_SIGMA_PX), 0,
                      MAX_SIGMA_PX)
    return f"{cols}x{rows} " + " ".join(f"{v:.4g}" for v in clipped.ravel())


def parse_grid(text, width_px: int | None, height_px: int | None) -> ProjectionGrid:
    """The grid a camera file states; ValueError saying what is wrong."""
    if not isinstance(text, str):
        raise ValueError(f"{text!r} is not a grid: \"COLSxROWS v v ...\"")
    head, _, rest = text.strip().partition(" ")
    try:
        cols, rows = (int(n) for n in head.lower().split("x"))
        values = np.array([float(v) for v in rest.split()])
    except ValueError:
        raise ValueError(f"{head!r} ... is not a grid: \"COLSxROWS v v ...\"") from None
    if cols < 2 or rows < 2:
        raise ValueError(f"a grid needs at least 2x2 nodes, not {cols}x{rows}")
    if values.size != cols * rows:
        raise ValueError(f"{cols}x{rows} needs {cols * rows} values, got {values.size}")
    if not np.all(np.isfinite(values)) or values.min() < 0 or values.max() > MAX_SIGMA_PX:
        raise ValueError(f"every value must be a number of pixels from 0 to {MAX_SIGMA_PX:g}")
    if width_px is None or height_px is None:
        raise ValueError("a grid needs the image size (image_width, image_height)")
    return ProjectionGrid(width_px, height_px, values.reshape(rows, cols))


def grid_of(camera) -> ProjectionGrid | None:
    """The camera's grid, None when its file has none (files are checked when loaded)."""
    text = (getattr(camera, "metadata", None) or {}).get(GRID_FIELD)
    if text is None:
        return None
    try:
        return parse_grid(text, camera.width_px, camera.height_px)
    except ValueError:
        return None


def local_camera_px(camera, grid: ProjectionGrid | None, camera_px: float,
                    corners_px) -> float:
    """``camera_px`` (the camera model's error from its file's figures, px per axis) with the
    file's scalar projection uncertainty replaced by the grid's, RMS over ``corners_px``."""
    if grid is None:
        return camera_px
    scalar = float((camera.metadata or {}).get(SCALAR_FIELD) or 0.0)
    rest2 = max(camera_px**2 - scalar**2, 0.0)
    local = grid.at(corners_px)
    return math.sqrt(rest2 + float(np.mean(local**2)))
