"""ArUco/AprilTag marker dictionaries: OpenCV's by name, as users type them (``6x6_250``,
``apriltag_36h11``), or a dictionary file.

A dictionary file is OpenCV's dictionary YAML, as ``Dictionary.writeDictionary`` and OpenCV's
aruco samples write it (docs/pads.md)::

    %YAML:1.0
    nmarkers: 35
    markersize: 6
    maxCorrectionBits: 5
    marker_0: "101011111011111001001001101100000000"
    ...

Each ``marker_N`` is the marker's ``markersize`` x ``markersize`` data bits, row by row from
the top left, 1 white. A file is named by its path (relative to the pad or board file that
names it, else to the working directory) and known inside vl by its absolute path.
"""

from __future__ import annotations

import functools
import os
import re
from dataclasses import dataclass
from pathlib import Path

from vlcli.errors import InputError, InputErrors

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


FILE_SUFFIXES = (".yml", ".yaml", ".json")
MAX_BITS_PER_SIDE = 16


def canonical_name(name: str, base_dir: str | Path | None = None) -> str:
    """``6x6_250``, ``dict_6x6_250`` and ``DICT_6X6_250`` all name ``DICT_6X6_250``; a dictionary
    file (``markers.yml``, resolved against ``base_dir``) is named by its absolute path."""
    text = str(name).strip()
    if is_file_name(text, base_dir):
        return _file_key(text, base_dir)
    key = text.upper().replace("-", "_")
    if not key.startswith("DICT_"):
        key = "DICT_" + key
    if key not in DICTIONARIES:
        known = ", ".join(n.removeprefix("DICT_").lower() for n in DICTIONARIES)
        raise InputError(f"unknown marker dictionary {name!r} (known: {known}; or an OpenCV "
                         "dictionary YAML file)")
    return key


def is_file_name(text: str, base_dir: str | Path | None = None) -> bool:
    """Does ``text`` name a dictionary file rather than one of OpenCV's dictionaries?"""
    if text.lower().endswith(FILE_SUFFIXES) or "/" in text or os.sep in text:
        return True
    key = text.upper().replace("-", "_")
    if (key if key.startswith("DICT_") else "DICT_" + key) in DICTIONARIES:
        return False  # OpenCV's names win over a stray file of that name
    return _resolve(text, base_dir).is_file()


def label(name: str) -> str:
    """How a dictionary is shown: ``6X6_250``, or a file's name."""
    return name.removeprefix("DICT_") if name in DICTIONARIES else Path(name).name


def _resolve(text: str, base_dir: str | Path | None) -> Path:
    path = Path(text).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return path.absolute()


def _file_key(text: str, base_dir: str | Path | None) -> str:
    path = _resolve(text, base_dir)
    if path.is_dir():
        raise InputError(f"{text!r} is a folder, not a dictionary file")
    if not path.is_file():
        raise InputError(f"no such dictionary file {text!r} (looked for {path})")
    key = os.path.normpath(str(path))
    _custom(key)  # read and check it now, so that the file's problems are said here
    return key


@dataclass(frozen=True)
class CustomDictionary:
    """A dictionary read from a file: its markers' data bits, and OpenCV's object."""

    path: str
    markers: int
    bits: int  # data bits per side
    max_correction_bits: int
    bytes_list: object  # what cv2.aruco.Dictionary holds, (markers, bytes, 4) uint8


def _custom(name: str) -> CustomDictionary:
    stat = os.stat(name)
    return _read_file(name, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=64)
def _read_file(path: str, _mtime_ns: int, _size: int) -> CustomDictionary:
    import numpy as np

    from vlcli.yaml_file import parse_yaml, read_text

    text = read_text(path)
    # OpenCV writes a %YAML:1.0 (or 1.2) directive PyYAML does not take; every scalar is read
    # as a string so that bit strings keep their leading zeros even when unquoted.
    body = re.sub(r"^\s*%YAML[: ][^\n]*\n", "", text)
    data = parse_yaml(body, path, strings=True)
    if isinstance(data, dict) and "nmarkers" not in data:
        nodes = [v for v in data.values() if isinstance(v, dict) and "nmarkers" in v]
        if len(nodes) == 1:  # written as writeDictionary(fs, "name")
            data = nodes[0]
    if not isinstance(data, dict) or "nmarkers" not in data:
        raise InputError("not an OpenCV dictionary file (it needs nmarkers, markersize and "
                         "marker_0, marker_1, ...)", source=path)
    problems: list[str] = []

    def whole(key: str, lo: int, hi: int | None = None, default: int | None = None) -> int | None:
        if key not in data:
            if default is None:
                problems.append(f"{key}: missing")
            return default
        value = data[key]
        if not isinstance(value, str) or not re.fullmatch(r"[+]?\d+", value.strip()):
            problems.append(f"{key}: {value!r} is not a whole number")
            return None
        number = int(value)
        if number < lo or (hi is not None and number > hi):
            problems.append(f"{key}: {number} is out of range [{lo}, {hi if hi else 'any'}]")
            return None
        return number

    n = whole("nmarkers", 1, 100_000)
    side = whole("markersize", 2, MAX_BITS_PER_SIDE)
    max_correction = whole("maxCorrectionBits", 0, None, default=0)
    encoding = data.get("dictEncoding", "0")
    if str(encoding).strip() not in ("0", ""):
        problems.append(f"dictEncoding: {encoding!r}: cell-ratio dictionaries are not supported "
                        "(only binary ones, dictEncoding 0)")
    rows = []
    if n is not None and side is not None:
        for i in range(n):
            key = f"marker_{i}"
            bits = data.get(key)
            if bits is None:
                problems.append(f"{key}: missing (nmarkers is {n})")
            elif not isinstance(bits, str) or not re.fullmatch(r"[01]*", bits.strip()):
                problems.append(f"{key}: {bits!r} is not a string of 0s and 1s")
            elif len(bits.strip()) != side * side:
                problems.append(f"{key}: has {len(bits.strip())} bits; a {side}x{side} marker "
                                f"has {side * side}")
            else:
                rows.append(np.array([c == "1" for c in bits.strip()], np.uint8)
                            .reshape(side, side))
            if len(problems) >= 5:
                break
    if problems:
        raise InputErrors(problems, source=path)
    import cv2

    bytes_list = np.concatenate([cv2.aruco.Dictionary.getByteListFromBits(b) for b in rows])
    return CustomDictionary(path, n, side, max_correction, bytes_list)


def size(name: str) -> int:
    """How many ids the dictionary has."""
    if name in DICTIONARIES:
        return DICTIONARIES[name][0]
    if is_file_name(str(name)):
        return _custom(canonical_name(name)).markers
    return DICTIONARIES[canonical_name(name)][0]


def bits_per_side(name: str) -> int:
    if name in DICTIONARIES:
        return DICTIONARIES[name][1]
    if is_file_name(str(name)):
        return _custom(canonical_name(name)).bits
    return DICTIONARIES[canonical_name(name)][1]


@functools.lru_cache(maxsize=None)
def _predefined(key: str):
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, key))


def get(name: str):
    """The ``cv2.aruco.Dictionary`` for ``name``."""
    if name not in DICTIONARIES and is_file_name(str(name)):
        import cv2

        custom = _custom(canonical_name(name))
        return cv2.aruco.Dictionary(custom.bytes_list, custom.bits, custom.max_correction_bits)
    return _predefined(canonical_name(name))


@functools.lru_cache(maxsize=4096)
def marker_cells(name: str, marker_id: int):
    """The marker as a (n, n) uint8 array of cells, border included: 0 black, 255 white.

    Row 0 is the marker's top edge as printed.
    """
    cells = bits_per_side(name) + 2
    image = get(name).generateImageMarker(int(marker_id), cells, borderBits=1)
    image.setflags(write=False)
    return image
