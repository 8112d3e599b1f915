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
from vlcli.detection.edges import refine_quads, refine_quads_sigma
from vlcli.detection.tracking import OUTER_EDGE_PX, OUTER_MAX_SCALE, downscale_for
from vlcli.detection.small_markers import SmallMarkerReader, edge_px, worth_reading
from vlcli.errors import InputError
from vlcli.pad import Marker, Pad
from vlcli.types import Detection, DetectionHint

# The second pass looks this far (a fraction of the outer marker's predicted edge, plus a few
# pixels) around the outer marker predicted from the inner one: the prediction extrapolates the
# inner marker's homography and so carries its corner noise several times over.
_ROI_MARGIN = 0.2
_ROI_MARGIN_PX = 6
_REACH_CELLS = 0.9  # the edge search's reach, in cells of the marker (its border is one cell)
_DARK = np.ones(1, dtype=bool)
# A marker found downscaled is refined at half resolution from this edge there (its cells 4 px
# wide and more), a smaller one at full resolution (_back_up).
_HALF_REFINED_EDGE_PX = 30.0
# Tracking tells OpenCV the outer marker's perimeter, predicted from its nested marker, to this
# fraction either way (the prediction is a few per cent off at most).
_SIZE_SLACK = 0.3
# A marker found downscaled is found again at full resolution in a box this much around its
# corners (OpenCV's threshold windows reach 6 px), plus this much per times downscaled (its
# corners' error): OpenCV's corners there are the whole image's search's.
_AGAIN_MARGIN_PX = 12
_AGAIN_MARGIN_SCALE_PX = 2
# An outer marker is looked for within this margin of where its track predicts it (within
# 5 px through bench/tracking.py's descents), painted white beyond: white paper in its quiet
# zone (a cell wide on vl's pads) stays white, the rest of what OpenCV would read there is
# farther than that from its outline than its candidate filtering looks (a tenth of its edge).
_OUTER_MARGIN_PX = 16
_OUTER_MARGIN_EDGE = 0.03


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
    # with an outer marker: its corners and this marker's quiet zone's outline, (1, 4, 2)
    # float32 on the pad (the second pass's crops)
    outer_pad_m: np.ndarray | None = None
    hole_pad_m: np.ndarray | None = None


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
        self._region_detector = None  # built at the first hint (tracking)
        self._sized: dict = {}  # (detector, its parameters) per dictionary (tracking)
        # One single-dictionary detector per dictionary with nested markers, for the 2nd pass.
        self._nested_detectors = {}
        self._entries: dict[tuple[str, int], _Entry] = {}
        for m in pad.markers:
            points = m.corners_pad_m()
            points.setflags(write=False)
            outer = pad.marker(m.nested_in, m.dictionary) if m.nested_in is not None else None
            self._entries[(m.dictionary, m.id)] = _Entry(m, points, outer) if outer is None \
                else _Entry(m, points, outer,
                            outer.corners_pad_m()[None, :, :2].astype(np.float32),
                            m.outline_pad_m(m.quiet_zone_m)[None].astype(np.float32))
            if outer is not None and m.dictionary not in self._nested_detectors:
                self._nested_detectors[m.dictionary] = cv2.aruco.ArucoDetector(
                    dictionaries.get(m.dictionary), _crop_parameters(self.params))

    def detect(self, image: np.ndarray, hint: DetectionHint | None = None) -> list[Detection]:
        """The pad's markers in ``image``; with a ``hint`` (tracking), only in its regions.
        A marker found in a region gets the corners the whole-image search gives it when
        OpenCV outlines it alike there (found downscaled, it is found again at full
        resolution: docs/locate.md, "Tracking")."""
        gray = to_gray(image)
        if hint is None:
            found, rejected = self._first_pass(gray)
        else:
            found, rejected, coarse = self._region_pass(gray, hint)
            if self._nested_detectors:
                # before the refinement, so that one pass refines every marker: the crops
                # are cut with a margin that dwarfs the inner markers' unrefined corners' error
                self._recover_outer_markers(gray, found, dict(zip(hint.tracked, hint.scales)),
                                            coarse, boxes=dict(zip(hint.tracked, zip(
                                                hint.regions_px, hint.corners_px))))
            if coarse:
                self._coarse_refined(gray, found, coarse)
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
        if self._nested_detectors and hint is None:
            self._recover_outer_markers(gray, found, sigma=sigma)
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

    def _first_pass(self, gray: np.ndarray, detector=None):
        """Pad markers found, by (dictionary, id), and the candidates OpenCV could not read."""
        detector = detector or self._detector
        if len(self._dictionaries) > 1:
            corners, ids, rejected, which = detector.detectMarkersMultiDict(gray)
            names = [self._dictionaries[int(i)] for i in np.asarray(which).ravel()]
        else:
            corners, ids, rejected = detector.detectMarkers(gray)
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

    def _region_pass(self, gray: np.ndarray, hint: DetectionHint):
        """:meth:`_first_pass` over the hint's regions, each at its scale, OpenCV's size limits
        set to mean the same pixels as over the whole image: the markers found, the candidates
        not read (those of regions searched at full resolution) and the keys of the markers
        found downscaled whose corners still need a refinement at full resolution to be
        within the edges' reach (:meth:`_back_up`)."""
        import cv2

        if self._region_detector is None:
            self._region_params = _crop_parameters(self.params)
            self._region_params.minDistanceToBorder = self.params.minDistanceToBorder
            self._region_detector = cv2.aruco.ArucoDetector(
                dictionaries.get(self._dictionaries[0]), self._region_params)
            if len(self._dictionaries) > 1:
                self._region_detector.setDictionaries(
                    [dictionaries.get(d) for d in self._dictionaries])
        h, w = gray.shape
        full = max(h, w)
        found: dict = {}
        best_scale: dict = {}
        rejected_all = [np.zeros((0, 4, 2))]
        near: dict = {}  # whether each marker's corners are within the edges' reach
        searched = self._searched(hint)
        boxes, scales = merge_regions(searched, w, h)
        for (x0, y0, x1, y1), scale, sizes in zip(boxes, scales,
                                                  _perimeters(searched, boxes, scales)):
            levels = _pyramid(gray[y0:y1, x0:x1], scale)
            crop = levels[-1]
            if min(crop.shape) < 8:
                continue
            side = max(crop.shape) * scale
            low = self.params.minMarkerPerimeterRate * full / side
            high = self.params.maxMarkerPerimeterRate * full / side
            if sizes is not None:  # only the markers predicted there (their cells dropped)
                low = max(low, (1 - _SIZE_SLACK) * sizes[0] / side)
                high = min(high, (1 + _SIZE_SLACK) * sizes[1] / side)
            self._region_params.minMarkerPerimeterRate = low
            self._region_params.maxMarkerPerimeterRate = high
            self._region_detector.setDetectorParameters(self._region_params)
            got, rejected = self._first_pass(crop, self._region_detector)
            offset = np.array([x0, y0], dtype=np.float64)
            for key, corners in got.items():
                again = None if scale == 1 else self._found_again(
                    gray, key, _upscaled(corners, scale) + offset, scale)
                if again is None:
                    corners, within = self._back_up(levels, corners, key)
                    corners = corners + offset
                else:
                    corners, within = again, True
                if key not in found or scale < best_scale[key] or (
                        scale == best_scale[key]
                        and edge_px(corners[None])[0] > edge_px(found[key][None])[0]):
                    found[key], best_scale[key], near[key] = corners, scale, within
            if scale == 1:
                rejected_all.append(rejected + offset)
        return found, np.concatenate(rejected_all), [k for k in found if not near[k]]

    def _searched(self, hint: DetectionHint) -> DetectionHint:
        """The hint without the regions of outer markers tracked with their nested marker:
        OpenCV rarely reads an outer marker around a marker it reads, so such a marker is
        looked for from its nested one (:meth:`_recover_outer_markers`) without a first try."""
        tracked = set(hint.tracked) - {None}
        skip = {(e.outer.dictionary, e.outer.id) for k, e in self._entries.items()
                if k in tracked and e.outer is not None}
        if not skip & tracked:
            return hint
        keep = [i for i in range(len(hint.regions_px))
                if i >= len(hint.tracked) or hint.tracked[i] not in skip]
        return DetectionHint(tuple(hint.regions_px[i] for i in keep),
                             tuple(hint.scales[i] for i in keep),
                             tuple(hint.tracked[i] for i in keep if i < len(hint.tracked)),
                             tuple(hint.corners_px[i] for i in keep
                                   if i < len(hint.corners_px)))

    def _sized_detector(self, dictionary: str, perimeter_rate: float, subpixel: bool):
        """The nested markers' detector for an outline of about ``perimeter_rate`` (perimeter
        over the image's longer side): smaller and larger outlines (the outer marker's cells,
        its nested markers) are dropped before OpenCV fits and reads them. ``subpixel``: its
        corners refined by OpenCV (cornerSubPix, its window a third of a cell), which on a
        half-size image brings them within the edges' reach at full resolution for less
        than a refinement pass of vl's own costs (:meth:`_back_up`; at 1/4 it leaves some a
        pixel off: bench/tracking.py at 1080p); without, OpenCV's corners are those the
        whole image's search gives."""
        import cv2

        got = self._sized.get(dictionary)
        if got is None:
            params = _crop_parameters(self.params)
            got = self._sized[dictionary] = (cv2.aruco.ArucoDetector(
                dictionaries.get(dictionary), params), params)
        detector, params = got
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX if subpixel \
            else self.params.cornerRefinementMethod
        params.minMarkerPerimeterRate = (1 - _SIZE_SLACK) * perimeter_rate
        params.maxMarkerPerimeterRate = (1 + _SIZE_SLACK) * perimeter_rate
        detector.setDetectorParameters(params)
        return detector

    def _found_again(self, image: np.ndarray, key, corners_px: np.ndarray, scale: int):
        """OpenCV's corners (4, 2) at full resolution of the marker ``key`` whose corners
        ``corners_px`` (4, 2, in ``image``'s pixels) were found at 1/``scale``, from a box of
        ``image`` just around them, None if OpenCV misses it there. The box holds every pixel
        OpenCV's thresholds and the marker's outline use, so the corners are those the whole
        image's search gives (then refined alike)."""
        h, w = image.shape
        m = _AGAIN_MARGIN_PX + _AGAIN_MARGIN_SCALE_PX * scale
        x0, y0 = np.maximum(np.floor(corners_px.min(axis=0) - m), 0).astype(int)
        x1 = int(min(np.ceil(corners_px[:, 0].max() + m) + 1, w))
        y1 = int(min(np.ceil(corners_px[:, 1].max() + m) + 1, h))
        crop = image[y0:y1, x0:x1].copy()
        _paint_outside(crop, (corners_px - np.array([x0, y0])).tolist(), m)
        perimeter = float(np.linalg.norm(corners_px - np.roll(corners_px, 1, axis=0),
                                         axis=1).sum())
        detector = self._sized_detector(key[0], perimeter / max(crop.shape), False)
        corners, ids, _ = detector.detectMarkers(crop)
        for c, marker_id in zip(corners, () if ids is None else ids.ravel()):
            if int(marker_id) == key[1]:
                return c.reshape(4, 2).astype(np.float64) + np.array([x0, y0], dtype=float)
        return None

    def _back_up(self, levels: list, corners: np.ndarray, key, subpixel: bool = False):
        """Corners (4, 2) found on the last of ``levels`` (:func:`_pyramid`), in the first's
        pixels, and whether they are within the edges' reach there. Found downscaled, they
        are a pixel or more off at full resolution: refined once at half resolution, they
        start the full resolution's refinement as close to the edges as OpenCV's corners
        found there would (``subpixel``: OpenCV refined them already). A small marker is
        refined better at full resolution (its cells are few pixels at half): it is left to
        :meth:`_coarse_refined` (after this from 1/4, which OpenCV's corners at 1/4 may lie
        beyond the reach of)."""
        if len(levels) == 1:
            return corners, True
        corners = _upscaled(corners, 2 ** (len(levels) - 2))
        edge = edge_px(corners[None])
        big = edge[0] >= _HALF_REFINED_EDGE_PX
        if self.refine and not subpixel and (big or len(levels) > 2):
            corners = refine_quads(levels[1], corners[None], _DARK, _REACH_CELLS * edge
                                   / self._entries[key].marker.cells)[0]
        return _upscaled(corners, 2), big or not self.refine

    def _coarse_refined(self, gray: np.ndarray, found: dict, keys: list) -> None:
        """Corners found downscaled (a pixel or two off) refined once at full resolution, in
        ``found``: the refinement every marker then gets starts on the edges, as from
        OpenCV's corners found at full resolution."""
        quads = np.array([found[k] for k in keys])
        cells = np.array([self._entries[k].marker.cells for k in keys])
        found.update(zip(keys, refine_quads(gray, quads, np.ones(len(keys), dtype=bool),
                                            _REACH_CELLS * edge_px(quads) / cells)))

    def _recover_outer_markers(self, gray: np.ndarray, found: dict,
                               scales: dict | None = None, coarse: list | None = None,
                               sigma: dict | None = None, boxes: dict | None = None) -> None:
        """Look again for each outer marker whose nested marker was found but it was not.
        ``scales`` (tracking): the scale to look for each (dictionary, id) at (1 for any
        other; at 1 with a box in ``boxes``, in that box: where its own track puts it), the
        corners left to the caller's refinement, the keys of those still to be brought
        within the edges' reach appended to ``coarse``; None: found at full resolution,
        refined, their corners' measured sigma (px) put in ``sigma``."""
        queue = list(found)
        while queue:
            entry = self._entries[queue.pop()]
            outer = entry.outer
            if outer is None or (outer.dictionary, outer.id) in found:
                continue
            key = (outer.dictionary, outer.id)
            scale = 1 if scales is None else _power_of_two(scales.get(key, 1))
            got = self._find_outer(gray, entry, found[(entry.marker.dictionary, entry.marker.id)],
                                   scale, refine=scales is None,
                                   box=boxes.get(key) if boxes and scale == 1 else None)
            if got is not None:
                found[key], within, s = got
                if sigma is not None:
                    sigma[key] = s
                if not within:
                    coarse.append(key)
                queue.append(key)

    def _find_outer(self, gray: np.ndarray, inner: _Entry, inner_px: np.ndarray,
                    scale: int = 1, refine: bool = True, box=None):
        """The outer marker's corners (4, 2), looked for at 1/``scale`` around where the
        nested marker puts it (first in ``box``, at full resolution, if given), whether they
        are within the edges' reach (:meth:`_back_up`) and their measured sigma (px; NaN
        unless refined here); None if not found."""
        import cv2

        outer = inner.outer
        H = cv2.getPerspectiveTransform(inner.points_pad_m[:, :2].astype(np.float32),
                                        inner_px.astype(np.float32))
        predicted = cv2.perspectiveTransform(inner.outer_pad_m, H)[0]
        h, w = gray.shape
        border = self.params.minDistanceToBorder
        pts = predicted.tolist()  # plain Python for four points, right after OpenCV ran
        if not all(border <= x <= w - 1 - border and border <= y <= h - 1 - border
                   for x, y in pts):
            return None  # not wholly in view: the detector would refuse it anyway
        sides = [math.dist(a, b) for a, b in zip(pts, pts[-1:] + pts[:-1])]
        side, perimeter = max(sides), sum(sides)
        hole = cv2.perspectiveTransform(inner.hole_pad_m, H)[0]
        got = None
        if box is not None:
            got = self._outer_in(gray, box[0], hole, outer, perimeter, 1, refine, box[1])
            # else where its nested marker puts it, as if its track were new
            scale = downscale_for(side, OUTER_EDGE_PX, OUTER_MAX_SCALE)
        if got is None:
            margin = _ROI_MARGIN * side + _ROI_MARGIN_PX
            x0, y0 = np.floor(predicted.min(axis=0) - margin).astype(int)
            x1, y1 = np.ceil(predicted.max(axis=0) + margin).astype(int) + 1
            while scale > 1 and side / scale < OUTER_EDGE_PX:  # OpenCV's corners too rough
                scale //= 2
            got = self._outer_in(gray, (x0, y0, x1, y1), hole, outer, perimeter, scale,
                                 refine)
        if got is None:
            return None
        corners, within = got
        if not (self.refine and refine):
            return corners, within, math.nan
        corners, s = refine_quads_sigma(gray, corners[None], np.ones(1, dtype=bool),
                                        _REACH_CELLS * edge_px(corners[None]) / outer.cells,
                                        self.camera)
        return corners[0], within, float(s[0])

    def _outer_in(self, gray: np.ndarray, box, hole_px: np.ndarray, outer: Marker,
                  perimeter_px: float, scale: int, refine: bool, outline=None):
        """The outer marker's corners (4, 2) looked for in ``box`` (clipped to the image) at
        1/``scale``, its nested marker's hole (``hole_px``, its outline) painted black, and
        whether they are within the edges' reach; None if not found. ``refine`` False
        (tracking): OpenCV told the outline's size (``perimeter_px``); found downscaled, found
        again at full resolution (:meth:`_found_again`). ``outline``: where its track
        predicts its corners, ``box`` the box around them plus a margin: searched within that
        margin (_OUTER_MARGIN's at most), what lies farther out painted white
        (:func:`_paint_outside`)."""
        import cv2

        if outline is not None:  # the margin the tracker gave, at most _OUTER_MARGIN's
            xs, ys = [c[0] for c in outline], [c[1] for c in outline]
            margin = min(min(xs) - box[0], min(ys) - box[1], box[2] - 1 - max(xs),
                         box[3] - 1 - max(ys), _OUTER_MARGIN_PX + _OUTER_MARGIN_EDGE
                         * math.sqrt((max(xs) - min(xs)) * (max(ys) - min(ys))))
            box = (math.floor(min(xs) - margin), math.floor(min(ys) - margin),
                   math.ceil(max(xs) + margin) + 1, math.ceil(max(ys) + margin) + 1)
        h, w = gray.shape
        x0, y0 = max(int(box[0]), 0), max(int(box[1]), 0)
        x1, y1 = min(int(box[2]), w), min(int(box[3]), h)
        if scale > 1:  # whole blocks: cv2.resize's fast path (20x faster)
            x1, y1 = x0 + (x1 - x0) // scale * scale, y0 + (y1 - y0) // scale * scale
        if x1 - x0 < 8 * scale or y1 - y0 < 8 * scale:
            return None
        crop = gray[y0:y1, x0:x1].copy()
        offset = np.array([x0, y0], dtype=np.float64)
        hole = hole_px - offset.astype(np.float32)
        cv2.fillPoly(crop, [np.round(hole * 16).astype(np.int32)], 0, cv2.LINE_8, 4)
        if outline is not None:
            _paint_outside(crop, [(x - x0, y - y0) for x, y in outline], margin)
        levels = _pyramid(crop, scale)
        detector = self._nested_detectors[outer.dictionary]
        if not refine:  # tracking: OpenCV told the outline's size, within what it may be
            detector = self._sized_detector(outer.dictionary, perimeter_px / scale
                                            / max(levels[-1].shape), scale == 2)
        corners, ids, _ = detector.detectMarkers(levels[-1])
        key = (outer.dictionary, outer.id)
        for c, marker_id in zip(corners, () if ids is None else ids.ravel()):
            if int(marker_id) == outer.id:
                c = c.reshape(4, 2).astype(np.float64)
                again = None if scale == 1 or refine else self._found_again(
                    crop, key, _upscaled(c, scale), scale)
                if again is not None:
                    return again + offset, True
                c, within = self._back_up(levels, c, key, not refine and scale == 2)
                return c + offset, within
        return None


def _perimeters(hint: DetectionHint, boxes: list, scales: list) -> list:
    """Per merged box (:func:`merge_regions`): the least and largest perimeter (px) of the
    markers predicted in the hint's regions merged into it, None if one of them comes
    without predicted corners (any size may be there)."""
    out = []
    for (bx0, by0, bx1, by1), scale in zip(boxes, scales):
        low, high = math.inf, 0.0
        for i, ((x0, y0, x1, y1), s) in enumerate(zip(hint.regions_px, hint.scales)):
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            if _power_of_two(s) != scale or not (bx0 <= cx <= bx1 and by0 <= cy <= by1):
                continue
            q = hint.corners_px[i] if i < len(hint.corners_px) else None
            if q is None:
                low = None
                break
            p = sum(math.dist(a, b) for a, b in zip(q, q[1:] + q[:1]))
            low, high = min(low, p), max(high, p)
        out.append(None if low is None or high == 0.0 else (low, high))
    return out


def _paint_outside(crop: np.ndarray, corners_px, margin_px: float) -> None:
    """Paint ``crop`` white, in place, farther than ``margin_px`` outside the quadrilateral
    ``corners_px`` (four (x, y), in its pixels): where a marker lies within a few pixels of
    that quadrilateral, OpenCV's thresholds on its outline (their windows reach 6 px) and the
    outline itself are as in the whole image, and the speckle contours the noise leaves in
    the box's corners (much of OpenCV's time there) are gone."""
    import cv2

    q = [(float(x), float(y)) for x, y in corners_px]
    area = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(q, q[1:] + q[:1]))
    normals = []  # outward, edge i from corner i to corner i+1
    for (x0, y0), (x1, y1) in zip(q, q[1:] + q[:1]):
        nx, ny = (y1 - y0, x0 - x1) if area > 0 else (y0 - y1, x1 - x0)
        length = math.hypot(nx, ny)
        if not length > 1e-9:
            return
        normals.append((nx / length, ny / length))
    grown = []
    for (x, y), (ax, ay), (bx, by) in zip(q, normals[-1:] + normals[:-1], normals):
        cos = ax * bx + ay * by  # corner i: edges i-1 and i, each moved out by the margin
        if not (cos > -0.5 and margin_px > 0):
            return
        grown.append((round(x + margin_px * (ax + bx) / (1 + cos)),
                      round(y + margin_px * (ay + by) / (1 + cos))))
    h, w = crop.shape
    rect = np.array([[-2, -2], [w + 1, -2], [w + 1, h + 1], [-2, h + 1]], dtype=np.int32)
    # between the rectangle and the grown quadrilateral (even-odd)
    cv2.fillPoly(crop, [rect, np.array(grown, dtype=np.int32)], 255)


def _power_of_two(scale) -> int:
    """The largest power of 2 not above ``scale`` (at least 1): the scales searched."""
    return 1 << (max(1, int(scale)).bit_length() - 1)


def _pyramid(image: np.ndarray, scale: int) -> list:
    """``image`` and its halves by area down to 1/``scale`` (a power of 2; ``image``'s sides
    multiples of it: cv2.resize's fast path)."""
    import cv2

    levels = [image]
    while 2 ** (len(levels) - 1) < scale:
        h, w = levels[-1].shape
        levels.append(cv2.resize(levels[-1], (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    return levels


def _upscaled(corners: np.ndarray, scale: int) -> np.ndarray:
    """Pixels of an image downscaled ``scale`` times by area, in the full image's pixels."""
    return corners if scale == 1 else (corners + 0.5) * scale - 0.5


def merge_regions(hint: DetectionHint, width_px: int, height_px: int):
    """The hint's regions clipped to the image, those of one scale that overlap merged into
    their bounding box (a marker is then searched once, not cut by a region's edge), each
    box's size made a multiple of its scale (a power of 2, below the hint's if it is not
    one): ``(boxes, scales)``."""
    boxes: list[list[int]] = []
    scales: list[int] = []
    for (x0, y0, x1, y1), scale in zip(hint.regions_px, hint.scales):
        box = [max(0, int(x0)), max(0, int(y0)), min(width_px, int(x1)), min(height_px, int(y1))]
        if box[2] > box[0] and box[3] > box[1]:
            boxes.append(box)
            scales.append(_power_of_two(scale))
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if scales[i] == scales[j] and a[0] < b[2] and b[0] < a[2] and a[1] < b[3] \
                        and b[1] < a[3]:
                    boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]),
                                max(a[3], b[3])]
                    del boxes[j], scales[j]
                    merged = True
                    break
            if merged:
                break
    for box, scale in zip(boxes, scales):
        box[2] = box[0] + (box[2] - box[0]) // scale * scale
        box[3] = box[1] + (box[3] - box[1]) // scale * scale
    return [tuple(b) for b in boxes], scales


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
