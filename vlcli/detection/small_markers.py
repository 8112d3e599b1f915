"""Reading markers that OpenCV found as candidates but could not decode, small ones above all.

At ~2 px a cell (a 6x6 marker ~16 px wide: the 135 mm marker seen from 8 m) blur leaves a lone
white cell darker than mid-grey, so thresholding cells, as OpenCV does, misreads bits; larger
markers are sometimes refused too (lens distortion bending a marker near the image corner). Here each
candidate's corners are refined first (:mod:`.edges`, by the caller), its cells sampled through the resulting
homography and the cell values correlated with every pad marker in its four rotations; a
candidate is read as a marker only when one pad marker matches well and clearly better than any
other. Only the pad's own ids can be read, which keeps false reads rare.
"""

from __future__ import annotations

import numpy as np

from vlcli.pad import dictionaries
from vlcli.pad import Marker

MIN_EDGE_PX = 8.0  # smaller candidates carry too little to read
MIN_SCORE = 0.45  # correlation with the best-matching marker, from synthetic frames (docs)
MIN_MARGIN = 0.2  # ... and its lead over the next best marker or rotation
_SUB = np.array([[-0.15, -0.15], [0.15, -0.15], [0.15, 0.15], [-0.15, 0.15]])


class SmallMarkerReader:
    """Reads candidates as the markers (all of one dictionary) of a pad."""

    def __init__(self, markers: list[Marker]) -> None:
        self.cells = markers[0].cells
        n = self.cells
        centres = np.array([[c + 0.5, r + 0.5] for r in range(n) for c in range(n)])
        grid = (centres[:, None, :] + _SUB[None]).reshape(-1, 2)
        self._grid_h = np.column_stack([grid, np.ones(len(grid))])  # (n*n*4, 3)
        self._canon = np.array([[0, 0], [n, 0], [n, n], [0, n]], dtype=np.float32)
        labels, templates = [], []
        for m in markers:
            cells = dictionaries.marker_cells(m.dictionary, m.id)
            for r in range(4):
                labels.append((m, r))
                templates.append((np.rot90(cells, r) > 127).ravel().astype(np.float64))
        t = np.array(templates)
        t -= t.mean(axis=1, keepdims=True)
        self._templates = t / np.linalg.norm(t, axis=1, keepdims=True)
        self._labels = labels

    def read(self, gray: np.ndarray, quads_px: np.ndarray) -> list[tuple[Marker, np.ndarray]]:
        """(marker, corners (4, 2) in OpenCV's order) for each candidate read.

        ``quads_px`` (K, 4, 2) are candidates chosen by :func:`worth_reading` with their corners
        already refined (:func:`vlcli.detection.edges.refine_quads`).
        """
        import cv2

        quads = np.asarray(quads_px, dtype=np.float64).reshape(-1, 4, 2)
        if len(quads) == 0:
            return []
        H = np.array([cv2.getPerspectiveTransform(self._canon, q.astype(np.float32))
                      for q in quads])
        p = self._grid_h @ H.transpose(0, 2, 1)  # (K, S, 3)
        uv = (p[..., :2] / p[..., 2:]).astype(np.float32)
        values = cv2.remap(gray, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
        v = values.reshape(len(quads), self.cells ** 2, len(_SUB)).mean(axis=2)
        v -= v.mean(axis=1, keepdims=True)
        v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)
        scores = v @ self._templates.T  # (K, markers * 4)
        order = np.argsort(-scores, axis=1)
        best: dict[int, tuple[float, Marker, np.ndarray]] = {}
        for k in range(len(quads)):
            first, second = scores[k, order[k, 0]], scores[k, order[k, 1]]
            if first < MIN_SCORE or first - second < MIN_MARGIN:
                continue
            marker, rotation = self._labels[order[k, 0]]
            if marker.id not in best or best[marker.id][0] < first:
                # the cells read are the marker turned ``rotation`` quarter turns
                best[marker.id] = (first, marker, np.roll(quads[k], rotation, axis=0))
        return [(m, c) for _, m, c in best.values()]


def worth_reading(candidates_px: np.ndarray) -> np.ndarray:
    """Which candidates (K, 4, 2) are of a size to read (a boolean mask)."""
    edge = edge_px(np.asarray(candidates_px, dtype=np.float64).reshape(-1, 4, 2))
    return edge >= MIN_EDGE_PX


def edge_px(quads: np.ndarray) -> np.ndarray:
    """The side of a square of the same area, per quadrilateral (K, 4, 2)."""
    d1, d2 = quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1]
    return np.sqrt(np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / 2)
