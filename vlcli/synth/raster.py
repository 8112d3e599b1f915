"""Filling polygons exactly: a pixel is painted when its centre lies inside the outline.

``cv2.fillPoly`` is fast but fills a ring of pixels around the polygon too: it rounds the
vertices and draws the outline with Bresenham lines. Here each outline is first cut into its
exact spans of pixel centres per row; each run of rows is then handed to ``fillPoly`` as a
staircase polygon with integer vertices whose outline pixels all lie inside those spans, so
OpenCV fills exactly the spans and nothing else, at OpenCV's speed.
"""

from __future__ import annotations

import numpy as np


def spans(polygons: list[np.ndarray], height: int, width: int):
    """Per row, the pixels whose centres are strictly inside each closed outline (even-odd
    rule): arrays ``(polygon, row, first, last)``, first <= last, clipped to the image."""
    sizes = np.array([len(p) for p in polygons], dtype=np.int64)
    a = np.concatenate(polygons).astype(float)
    ends = np.cumsum(sizes)
    nxt = np.arange(len(a)) + 1
    nxt[ends - 1] = ends - sizes
    b = a[nxt]
    ya, yb = a[:, 1], b[:, 1]
    # Rows crossed by each edge: those in [min(ya, yb), max(ya, yb)), so every row meets a
    # closed outline an even number of times.
    lo = np.maximum(np.ceil(np.minimum(ya, yb)), 0)
    hi = np.minimum(np.ceil(np.maximum(ya, yb)) - 1, height - 1)
    n = np.maximum(hi - lo + 1, 0).astype(np.int64)
    e = np.repeat(np.arange(len(a)), n)
    row = lo[e] + np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    x = a[e, 0] + (row - ya[e]) / (yb[e] - ya[e]) * (b[e, 0] - a[e, 0])
    pid = np.repeat(np.arange(len(polygons)), sizes)[e]
    order = np.lexsort((x, row, pid))
    pid, row, x = pid[order][0::2], row[order][0::2], x[order]
    first = np.maximum(np.floor(x[0::2]) + 1, 0)
    last = np.minimum(np.ceil(x[1::2]) - 1, width - 1)
    keep = first <= last
    return (pid[keep], row[keep].astype(np.int64), first[keep].astype(np.int64),
            last[keep].astype(np.int64))


def contours(pid, row, first, last, count: int) -> list[list[np.ndarray]]:
    """Per polygon, int32 contours that ``cv2.fillPoly(..., LINE_8)`` fills to exactly the spans."""
    out: list[list[np.ndarray]] = [[] for _ in range(count)]
    if len(pid) == 0:
        return out
    key = pid * (1 << 32) + row
    new = np.r_[True, key[1:] != key[:-1]]
    group = np.cumsum(new) - 1
    single = np.bincount(group)[group] == 1
    for i in np.nonzero(~single)[0]:  # rows cut into several spans: one flat contour each
        out[pid[i]].append(np.array([[first[i], row[i]], [last[i], row[i]]], np.int32))
    s = np.nonzero(single)[0]
    if len(s) == 0:
        return out
    p, r, f, la = pid[s], row[s], first[s], last[s]
    link = (p[1:] == p[:-1]) & (r[1:] == r[:-1] + 1) & (f[1:] <= la[:-1]) & (f[:-1] <= la[1:])
    # Staircase corners between rows r and r + 1, always inside one of the two spans.
    grow_l, grow_r = f[1:] <= f[:-1], la[1:] >= la[:-1]
    left_corner = np.where(grow_l[:, None], np.column_stack([f[:-1], r[1:]]),
                           np.column_stack([f[1:], r[:-1]]))
    right_corner = np.where(grow_r[:, None], np.column_stack([la[:-1], r[1:]]),
                            np.column_stack([la[1:], r[:-1]]))
    left, right = np.column_stack([f, r]), np.column_stack([la, r])
    breaks = np.nonzero(~link)[0] + 1
    for r0, r1 in zip(np.r_[0, breaks], np.r_[breaks, len(s)]):
        m = r1 - r0
        rc = np.empty((2 * m - 1, 2), np.int64)
        rc[0::2], rc[1::2] = right[r0:r1], right_corner[r0:r1 - 1]
        lc = np.empty((2 * m - 1, 2), np.int64)
        lc[0::2], lc[1::2] = left[r0:r1], left_corner[r0:r1 - 1]
        out[p[r0]].append(np.concatenate([rc, lc[::-1]]).astype(np.int32))
    return out


def paint(image: np.ndarray, outlines: list[np.ndarray], values, scale: int = 1) -> np.ndarray:
    """Fill closed ``outlines`` (pixel coordinates of an image ``scale`` times smaller) into
    ``image`` in order, later over earlier, each with its value; pixel centres decide."""
    import cv2

    if not outlines:
        return image
    k = int(scale)
    fine = [np.asarray(o, dtype=float) * k + (k - 1) / 2 for o in outlines] if k != 1 else outlines
    h, w = image.shape[:2]
    per_polygon = contours(*spans(fine, h, w), len(fine))
    for cs, value in zip(per_polygon, np.broadcast_to(values, (len(fine),))):
        if cs:
            cv2.fillPoly(image, cs, float(value), cv2.LINE_8)
    return image
