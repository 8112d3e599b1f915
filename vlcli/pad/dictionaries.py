"""OpenCV ArUco/AprilTag dictionaries by name, as users type them (``6x6_250``, ``apriltag_36h11``)."""

from __future__ import annotations

import functools

from vlcli.errors import InputError

# Names and sizes of OpenCV's predefined dictionaries, so validation need not import cv2.
# (ids in the dictionary, data bits per side)
DICTIONARIES: dict[str, tuple[int, int]] = {
    "DICT_4X4_50": (50, 4), "DICT_4X4_100": (100, 4), "DICT_4X4_250": (250, 4),
    "DICT_4X4_1000": (1000, 4),
    "DICT_5X5_50": (50, 5), "DICT_5X5_100": (100, 5), "DICT_5X5_250": (250, 5),
    "DICT_5X5_1000": (1000, 5),
    "DICT_6X6_50": (50, 6), "DICT_6X6_100": (100, 6), "DICT_6X6_250": (250, 6),
    "DICT_6X6_1000": (1000, 6),
    "DICT_7X7_50": (50, 7), "DICT_7X7_100": (100, 7), "DICT_7X7_250": (250, 7),
    "DICT_7X7_1000": (1000, 7),
    "DICT_ARUCO_ORIGINAL": (1024, 5),
    "DICT_ARUCO_MIP_36H12": (250, 6),
    "DICT_APRILTAG_16H5": (30, 4), "DICT_APRILTAG_25H9": (35, 5),
    "DICT_APRILTAG_36H10": (2320, 6), "DICT_APRILTAG_36H11": (587, 6),
}


def canonical_name(name: str) -> str:
    """``6x6_250``, ``dict_6x6_250`` and ``DICT_6X6_250`` all name ``DICT_6X6_250``."""
    key = str(name).strip().upper().replace("-", "_")
    if not key.startswith("DICT_"):
        key = "DICT_" + key
    if key not in DICTIONARIES:
        known = ", ".join(n.removeprefix("DICT_").lower() for n in DICTIONARIES)
        raise InputError(f"unknown marker dictionary {name!r} (known: {known})")
    return key


def size(name: str) -> int:
    """How many ids the dictionary has."""
    return DICTIONARIES[canonical_name(name)][0]


def bits_per_side(name: str) -> int:
    return DICTIONARIES[canonical_name(name)][1]


@functools.lru_cache(maxsize=None)
def get(name: str):
    """The ``cv2.aruco.Dictionary`` for ``name``."""
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, canonical_name(name)))


@functools.lru_cache(maxsize=4096)
def marker_cells(name: str, marker_id: int):
    """The marker as a (n, n) uint8 array of cells, border included: 0 black, 255 white.

    Row 0 is the marker's top edge as printed.
    """
    import cv2

    cells = bits_per_side(name) + 2
    image = cv2.aruco.generateImageMarker(get(name), int(marker_id), cells, borderBits=1)
    image.setflags(write=False)
    return image
