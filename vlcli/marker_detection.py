"""Finding a pad's ArUco/AprilTag markers in a grey image, nested markers included.

OpenCV's detector drops a marker candidate once a marker inside it decodes, so a marker with
another nested in its centre is missed whenever the inner one is seen. vl's pads give every
outer marker centre bits that are black, so painting the detected inner marker's hole black
restores the outer marker exactly; a second pass then finds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli import dictionaries
from vlcli.pad import Marker, Pad


@dataclass(frozen=True)
class MarkerHit:
    marker: Marker
    corners_px: np.ndarray  # (4, 2) float, OpenCV corner order


def default_parameters():
    import cv2

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return params


def _detector(dictionary: str, params):
    import cv2

    return cv2.aruco.ArucoDetector(dictionaries.get(dictionary), params)


def _hole_polygon_px(inner: Marker, corners_px: np.ndarray) -> np.ndarray:
    """The inner marker's square plus its quiet zone, in pixels, via the marker's homography."""
    import cv2

    h = inner.size_m / 2
    local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]], dtype=np.float32)
    H = cv2.getPerspectiveTransform(local, corners_px.astype(np.float32))
    g = h + inner.quiet_zone_m
    grown = np.array([[[-g, g], [g, g], [g, -g], [-g, -g]]], dtype=np.float32)
    return cv2.perspectiveTransform(grown, H)[0]


def detect_pad_markers(gray: np.ndarray, pad: Pad, params=None) -> list[MarkerHit]:
    """Every marker of ``pad`` visible in ``gray``; ids not on the pad are dropped."""
    import cv2

    params = params or default_parameters()
    hits: dict[tuple[str, int], MarkerHit] = {}
    for dictionary in pad.dictionaries:
        detector = _detector(dictionary, params)
        image = gray
        while True:
            corners, ids, _ = detector.detectMarkers(image)
            new = []
            for c, marker_id in zip(corners, [] if ids is None else ids.ravel()):
                marker = pad.marker(int(marker_id), dictionary)
                if marker is not None and (dictionary, marker.id) not in hits:
                    hits[(dictionary, marker.id)] = MarkerHit(marker, c.reshape(4, 2).astype(float))
                    new.append(marker)
            hidden = [m for m in new if m.nested_in is not None
                      and (dictionary, m.nested_in) not in hits]
            if not hidden:
                break
            image = image.copy() if image is gray else image
            for inner in hidden:
                hole = _hole_polygon_px(inner, hits[(dictionary, inner.id)].corners_px)
                cv2.fillPoly(image, [np.round(hole * 16).astype(np.int32)], 0, cv2.LINE_8, 4)
    return list(hits.values())
