"""A pad as a list of filled shapes in the pad frame: what the PDF, raster and synthetic-camera
writers paint.

Shapes are painted in order, later over earlier: rings, nested squares, then markers with
their quiet zones, outer markers before the markers nested in them. :func:`sample` gives the
printed grey level at any pad point exactly, so rasters and renders have exact ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.pad import dictionaries
from vlcli.pad import Marker, Pad

BLACK = 0
WHITE = 255


@dataclass(frozen=True)
class Polygon:
    """A filled convex polygon, (N, 2) vertices in the pad frame."""

    points_m: np.ndarray
    color: int


@dataclass(frozen=True)
class Disc:
    center_m: tuple[float, float]
    radius_m: float
    color: int


@dataclass(frozen=True)
class Grid:
    """A square of black and white cells (a marker): ``cells[0, 0]`` is its top-left cell."""

    center_m: tuple[float, float]
    size_m: float
    rotation_rad: float
    cells: np.ndarray  # (n, n) uint8, 0 black, 255 white

    def to_local(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        dx, dy = x - self.center_m[0], y - self.center_m[1]
        return c * dx + s * dy, -s * dx + c * dy

    def polygons(self) -> list[Polygon]:
        """The grid as a black square with its white cells merged into horizontal runs."""
        n = self.cells.shape[0]
        cell, half = self.size_m / n, self.size_m / 2
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        rot = np.array([[c, -s], [s, c]])

        def place(local: np.ndarray) -> np.ndarray:
            return local @ rot.T + np.asarray(self.center_m)

        out = [Polygon(place(_rect(-half, -half, half, half)), BLACK)]
        for row in range(n):
            col = 0
            while col < n:
                if self.cells[row, col] != WHITE:
                    col += 1
                    continue
                start = col
                while col < n and self.cells[row, col] == WHITE:
                    col += 1
                out.append(Polygon(place(_rect(-half + start * cell, half - (row + 1) * cell,
                                               -half + col * cell, half - row * cell)), WHITE))
        return out


Shape = Polygon | Disc | Grid


def _rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y1], [x1, y1], [x1, y0], [x0, y0]], dtype=float)


def marker_shapes(marker: Marker) -> list[Shape]:
    """The marker's white quiet zone (if any) and its cells."""
    shapes: list[Shape] = []
    if marker.quiet_zone_m > 0:
        shapes.append(Polygon(marker.outline_pad_m(marker.quiet_zone_m), WHITE))
    cells = dictionaries.marker_cells(marker.dictionary, marker.id)
    shapes.append(Grid(marker.center_m, marker.size_m, marker.rotation_rad, cells))
    return shapes


def nesting_depth(pad: Pad, marker: Marker) -> int:
    depth, seen = 0, set()
    while marker.nested_in is not None and marker.id not in seen:
        seen.add(marker.id)
        outer = pad.marker(marker.nested_in, marker.dictionary)
        if outer is None:
            break
        marker, depth = outer, depth + 1
    return depth


def pad_shapes(pad: Pad) -> list[Shape]:
    """Every shape of the pad in painting order (white page background not included)."""
    shapes: list[Shape] = []
    for ring in pad.rings:
        shapes.append(Disc(ring.center_m, ring.radius_m, BLACK))
        if ring.inner_radius_m > 0:
            shapes.append(Disc(ring.center_m, ring.inner_radius_m, WHITE))
    for pattern in pad.nested_squares:
        for square in pattern.squares():
            shapes.append(Polygon(square.outline_pad_m(), BLACK if square.color == "black" else WHITE))
    for marker in sorted(pad.markers, key=lambda m: nesting_depth(pad, m)):
        shapes.extend(marker_shapes(marker))
    return shapes


def shape_bounds(shape: Shape) -> tuple[float, float, float, float]:
    """Axis-aligned box (xmin, ymin, xmax, ymax) holding the shape."""
    if isinstance(shape, Disc):
        (x, y), r = shape.center_m, shape.radius_m
        return x - r, y - r, x + r, y + r
    if isinstance(shape, Grid):
        r = shape.size_m / math.sqrt(2)
        x, y = shape.center_m
        return x - r, y - r, x + r, y + r
    p = shape.points_m
    return float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max())


def _inside(shape: Shape, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Mask of points inside ``shape`` and, for a grid, the cell values there."""
    if isinstance(shape, Disc):
        return (x - shape.center_m[0]) ** 2 + (y - shape.center_m[1]) ** 2 < shape.radius_m ** 2, None
    if isinstance(shape, Grid):
        lx, ly = shape.to_local(x, y)
        half = shape.size_m / 2
        mask = (np.abs(lx) < half) & (np.abs(ly) < half)
        n = shape.cells.shape[0]
        col = np.clip(((lx[mask] + half) / shape.size_m * n).astype(int), 0, n - 1)
        row = np.clip(((half - ly[mask]) / shape.size_m * n).astype(int), 0, n - 1)
        return mask, shape.cells[row, col]
    p = shape.points_m
    area = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    sign = 1.0 if area > 0 else -1.0
    mask = np.ones(x.shape, dtype=bool)
    for i in range(len(p)):
        ax, ay = p[i]
        bx, by = p[(i + 1) % len(p)]
        mask &= sign * ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) > 0
    return mask, None


def sample(shapes: list[Shape], x: np.ndarray, y: np.ndarray, background: int = WHITE) -> np.ndarray:
    """The printed grey level (uint8) at pad points ``(x, y)`` (metres, any equal shapes)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    shape_of_input = x.shape
    x, y = x.ravel(), y.ravel()
    out = np.full(x.shape, background, dtype=np.uint8)
    if x.size == 0:
        return out.reshape(shape_of_input)
    # Points sorted by x let each shape find its candidates by bisection, not a full scan.
    order = np.argsort(x, kind="stable")
    xs = x[order]
    for shape in shapes:
        bx0, by0, bx1, by1 = shape_bounds(shape)
        lo, hi = np.searchsorted(xs, bx0, "left"), np.searchsorted(xs, bx1, "right")
        if lo >= hi:
            continue
        idx = order[lo:hi]
        idx = idx[(y[idx] >= by0) & (y[idx] <= by1)]
        if idx.size == 0:
            continue
        mask, values = _inside(shape, x[idx], y[idx])
        out[idx[mask]] = shape.color if values is None else values
    return out.reshape(shape_of_input)


def rasterize(pad: Pad | None, px_per_m: float,
              bounds_m: tuple[float, float, float, float] | None = None,
              shapes: list[Shape] | None = None, oversample: int = 1) -> np.ndarray:
    """The pad as a grey uint8 image, white background, ``px_per_m`` pixels per metre.

    Pixel (0, 0) covers the top-left corner of ``bounds_m`` (default: the pad's printed area);
    rows run down, i.e. along -y of the pad frame; pixel centres are at integer coordinates,
    so pad point (x, y) is at column (x - xmin) * px_per_m - 0.5, row (ymax - y) * px_per_m - 0.5.
    Each pixel is the mean of ``oversample``² exact samples.
    """
    xmin, ymin, xmax, ymax = bounds_m or pad.bounds_m
    shapes = pad_shapes(pad) if shapes is None else shapes
    width = max(1, int(round((xmax - xmin) * px_per_m)))
    height = max(1, int(round((ymax - ymin) * px_per_m)))
    k = max(1, int(oversample))
    offsets = (np.arange(k) + 0.5) / k
    acc = np.zeros((height, width), dtype=np.float32) if k > 1 else None
    for oy in offsets:
        for ox in offsets:
            layer = np.full((height, width), WHITE, dtype=np.uint8)
            for shape in shapes:
                # Only the pixels whose sample point can fall inside the shape's box.
                bx0, by0, bx1, by1 = shape_bounds(shape)
                c0 = max(0, int(math.floor((bx0 - xmin) * px_per_m - ox)))
                c1 = min(width, int(math.ceil((bx1 - xmin) * px_per_m - ox)) + 1)
                r0 = max(0, int(math.floor((ymax - by1) * px_per_m - oy)))
                r1 = min(height, int(math.ceil((ymax - by0) * px_per_m - oy)) + 1)
                if c0 >= c1 or r0 >= r1:
                    continue
                x = xmin + (np.arange(c0, c1) + ox) / px_per_m
                y = ymax - (np.arange(r0, r1) + oy) / px_per_m
                xx, yy = np.meshgrid(x, y)
                mask, values = _inside(shape, xx, yy)
                window = layer[r0:r1, c0:c1]
                window[mask] = shape.color if values is None else values
            if acc is None:
                return layer
            acc += layer
    return np.clip(np.round(acc / (k * k)), 0, 255).astype(np.uint8)
