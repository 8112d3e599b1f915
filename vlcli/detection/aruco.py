"""Finding a pad's ArUco/AprilTag markers in an image, nested markers included.

Per frame: OpenCV's detector once over the image; the candidates it could not read read again
(:mod:`.small_markers`); every corner refined (:mod:`.edges`, one pass for all); and, for a
nested marker found without the marker around it, OpenCV again over that marker's region only.
OpenCV often drops a marker once a marker nested in its centre decodes (the inner marker's
white cells spoil the outer one's centre bits); vl's pads give every outer marker black centre
cells, so painting the inner marker's hole black restores the outer marker exactly.

Everything per pad is built once (:class:`ArucoPadDetector`). docs/locate.md has the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.pad import dictionaries
from vlcli.detection.edges import refine_quads_sigma
from vlcli.detection.small_markers import SmallMarkerReader, edge_px, worth_reading
from vlcli.errors import InputError
from vlcli.pad import Marker, Pad
from vlcli.types import Detection

# The second pass looks this far (a fraction of the outer marker's predicted edge, plus a few
# pixels) around the outer marker predicted from the inner one: the prediction extrapolates the
# inner marker's homography and so carries its corner noise several times over.
_ROI_MARGIN = 0.2
_ROI_MARGIN_PX = 6
_REACH_CELLS = 0.9  # the edge search's reach, in cells of the marker (its border is one cell)


def default_parameters():
    """OpenCV detector parameters for vl's pads (measured in docs/locate.md)."""
    import cv2

    params = cv2.aruco.DetectorParameters()
    # OpenCV's own corner refinement is not spent: vlcli.detection.edges refines the corners,
    # more exactly on small markers.
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    # Two adaptive-threshold windows, 5 and 13 px, instead of 3, 13 and 23: a third less
    # work, and with small_markers reading what OpenCV refuses, as many markers found.
    params.adaptiveThreshWinSizeMin = 5
    params.adaptiveThreshWinSizeMax = 13
    params.adaptiveThreshWinSizeStep = 8
    # A marker whose sheet ends a few pixels outside it (aruco-nested's 1 m marker from 6 m)
    # is otherwise dropped as "too close" to the sheet's own outline.
    params.minMarkerDistanceRate = 0.05
    return params


def _crop_parameters(params):
    """``params`` for the second pass's crops: their edges are not the image's (whether the
    outer marker is clear of the image's edge is checked on its prediction), so a marker
    near a crop's edge is not refused for it."""
    import cv2

    crop = cv2.aruco.DetectorParameters()
    for name in dir(params):
        if not name.startswith("_") and not callable(getattr(params, name)):
            try:
                setattr(crop, name, getattr(params, name))
            except (AttributeError, TypeError):
                pass
    crop.minDistanceToBorder = 0
    return crop


def to_gray(image: np.ndarray) -> np.ndarray:
    """A grey uint8 view of a grey, BGR or BGRA image."""
    import cv2

    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    raise ValueError(f"not an image: array of shape {image.shape}")


@dataclass(frozen=True)
class _Entry:
    marker: Marker
    points_pad_m: np.ndarray  # (4, 3), read-only, shared by every Detection of this marker
    outer: Marker | None  # the marker this one is nested in, if it is on the pad


class ArucoPadDetector:
    """The markers of one pad, found by OpenCV's ArucoDetector (every ArUco/AprilTag
    dictionary), small ones read again by :mod:`.small_markers`, all corners refined to
    sub-pixel by :mod:`.edges`. Ids not on the pad are ignored."""

    def __init__(self, pad: Pad, camera=None, params=None, refine: bool = True,
                 read_small: bool = True) -> None:
        import cv2

        if not pad.markers:
            raise InputError(f"pad {pad.name!r} has no ArUco/AprilTag markers for the aruco "
                             "detector (try --detector squares)")
        self.pad = pad
        self.camera = camera  # its lens is taken out of the corner refinement's edge fits
        self.params = params or default_parameters()
        self.refine = refine
        self._dictionaries = pad.dictionaries
        self._detector = cv2.aruco.ArucoDetector(dictionaries.get(self._dictionaries[0]),
                                                 self.params)
        if len(self._dictionaries) > 1:
            self._detector.setDictionaries([dictionaries.get(d) for d in self._dictionaries])
        self._readers = {d: SmallMarkerReader([m for m in pad.markers if m.dictionary == d])
                         for d in self._dictionaries} if read_small else {}
        self._candidate_cells = min(m.cells for m in pad.markers)
        # One single-dictionary detector per dictionary with nested markers, for the 2nd pass.
        self._nested_detectors = {}
        self._entries: dict[tuple[str, int], _Entry] = {}
        for m in pad.markers:
            points = m.corners_pad_m()
            points.setflags(write=False)
            outer = pad.marker(m.nested_in, m.dictionary) if m.nested_in is not None else None
            self._entries[(m.dictionary, m.id)] = _Entry(m, points, outer)
            if outer is not None and m.dictionary not in self._nested_detectors:
                self._nested_detectors[m.dictionary] = cv2.aruco.ArucoDetector(
                    dictionaries.get(m.dictionary), _crop_parameters(self.params))

    def detect(self, image: np.ndarray) -> list[Detection]:
        gray = to_gray(image)
        found, rejected = self._first_pass(gray)
        candidates = self._worth_reading(rejected, found) if self._readers else rejected[:0]
        keys = list(found)
        quads = np.concatenate([np.array([found[k] for k in keys]).reshape(-1, 4, 2),
                                candidates])
        sigmas = np.full(len(quads), np.nan)
        if self.refine and len(quads):  # one pass over markers and candidates alike
            cells = [self._entries[k].marker.cells for k in keys] \
                + [self._candidate_cells] * len(candidates)
            quads, sigmas = refine_quads_sigma(gray, quads, np.ones(len(quads), dtype=bool),
                                               _REACH_CELLS * edge_px(quads) / np.array(cells),
                                               self.camera)
        found = dict(zip(keys, quads[:len(keys)]))
        sigma = dict(zip(keys, sigmas[:len(keys)]))
        if len(candidates):
            centres = quads[len(keys):].mean(axis=1)
            for name, reader in self._readers.items():
                for marker, corners in reader.read(gray, quads[len(keys):]):
                    if (name, marker.id) not in found:
                        found[(name, marker.id)] = corners
                        k = int(np.argmin(((centres - corners.mean(axis=0)) ** 2).sum(axis=1)))
                        sigma[(name, marker.id)] = sigmas[len(keys) + k]
        if self._nested_detectors:
            self._recover_outer_markers(gray, found, sigma)
        out = []
        for key, corners in found.items():
            entry = self._entries[key]
            s = sigma.get(key, math.nan)
            out.append(Detection(marker_id=entry.marker.id, corners_px=corners,
                                 points_pad_m=entry.points_pad_m, size_m=entry.marker.size_m,
                                 kind="aruco", dictionary=entry.marker.dictionary,
                                 corner_sigma_px=float(s) if math.isfinite(s) else None))
        return out

    def _worth_reading(self, rejected: np.ndarray, found: dict) -> np.ndarray:
        """Candidates of a readable size, leaving out those inside markers already found."""
        if not len(rejected):
            return rejected
        rejected = rejected[worth_reading(rejected)]
        if found and len(rejected):
            quads = np.array(list(found.values()))
            centres = quads.mean(axis=1)
            radius2 = ((quads[:, 0] - quads[:, 2]) ** 2).sum(axis=1) / 4
            d2 = ((rejected.mean(axis=1)[:, None] - centres[None]) ** 2).sum(axis=2)
            rejected = rejected[(d2 > radius2).all(axis=1)]
        return rejected

    def _first_pass(self, gray: np.ndarray):
        """Pad markers found, by (dictionary, id), and the candidates OpenCV could not read."""
        if len(self._dictionaries) > 1:
            corners, ids, rejected, which = self._detector.detectMarkersMultiDict(gray)
            names = [self._dictionaries[int(i)] for i in np.asarray(which).ravel()]
        else:
            corners, ids, rejected = self._detector.detectMarkers(gray)
            names = [self._dictionaries[0]] * (0 if ids is None else len(ids))
        found = {}
        for c, marker_id, name in zip(corners, () if ids is None else ids.ravel(), names):
            key = (name, int(marker_id))
            if key in self._entries:
                c = c.reshape(4, 2).astype(np.float64)
                # the same id twice: the larger is the marker's outline
                if key not in found or edge_px(c[None])[0] > edge_px(found[key][None])[0]:
                    found[key] = c
        rejected = np.array(rejected, dtype=np.float64).reshape(-1, 4, 2)
        return found, rejected

    def _recover_outer_markers(self, gray: np.ndarray, found: dict, sigma: dict) -> None:
        """Look again for each outer marker whose nested marker was found but it was not."""
        queue = list(found)
        while queue:
            entry = self._entries[queue.pop()]
            outer = entry.outer
            if outer is None or (outer.dictionary, outer.id) in found:
                continue
            got = self._find_outer(gray, entry, found[(entry.marker.dictionary,
                                                       entry.marker.id)])
            if got is not None:
                found[(outer.dictionary, outer.id)], sigma[(outer.dictionary, outer.id)] = got
                queue.append((outer.dictionary, outer.id))

    def _find_outer(self, gray: np.ndarray, inner: _Entry, inner_px: np.ndarray):
        import cv2

        outer = inner.outer
        H = cv2.getPerspectiveTransform(inner.points_pad_m[:, :2].astype(np.float32),
                                        inner_px.astype(np.float32))
        predicted = cv2.perspectiveTransform(
            outer.corners_pad_m()[None, :, :2].astype(np.float32), H)[0]
        h, w = gray.shape
        border = self.params.minDistanceToBorder
        if predicted.min() < border or predicted[:, 0].max() > w - 1 - border \
                or predicted[:, 1].max() > h - 1 - border:
            return None  # not wholly in view: the detector would refuse it anyway
        side = float(np.linalg.norm(predicted - np.roll(predicted, 1, axis=0), axis=1).max())
        margin = _ROI_MARGIN * side + _ROI_MARGIN_PX
        x0, y0 = np.maximum(np.floor(predicted.min(axis=0) - margin), 0).astype(int)
        x1 = int(min(np.ceil(predicted[:, 0].max() + margin) + 1, w))
        y1 = int(min(np.ceil(predicted[:, 1].max() + margin) + 1, h))
        crop = gray[y0:y1, x0:x1].copy()
        hole = cv2.perspectiveTransform(
            inner.marker.outline_pad_m(inner.marker.quiet_zone_m)[None].astype(np.float32), H)[0]
        hole -= np.array([x0, y0], dtype=np.float32)
        cv2.fillPoly(crop, [np.round(hole * 16).astype(np.int32)], 0, cv2.LINE_8, 4)
        corners, ids, _ = self._nested_detectors[outer.dictionary].detectMarkers(crop)
        for c, marker_id in zip(corners, () if ids is None else ids.ravel()):
            if int(marker_id) == outer.id:
                corners = c.reshape(1, 4, 2).astype(np.float64) + np.array([x0, y0], dtype=float)
                if not self.refine:
                    return corners[0], math.nan
                corners, s = refine_quads_sigma(gray, corners, np.ones(1, dtype=bool),
                                                _REACH_CELLS * edge_px(corners) / outer.cells,
                                                self.camera)
                return corners[0], float(s[0])
        return None


@dataclass(frozen=True)
class MarkerHit:
    marker: Marker
    corners_px: np.ndarray  # (4, 2) float, OpenCV corner order


def detect_pad_markers(gray: np.ndarray, pad: Pad, params=None) -> list[MarkerHit]:
    """Every marker of ``pad`` visible in ``gray``; ids not on the pad are dropped.

    A one-off convenience: per-frame code builds an :class:`ArucoPadDetector` once instead.
    """
    detector = ArucoPadDetector(pad, params=params)
    return [MarkerHit(pad.marker(d.marker_id, d.dictionary), d.corners_px)
            for d in detector.detect(gray)]
