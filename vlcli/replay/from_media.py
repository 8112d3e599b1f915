"""A video file, a folder of images with their times in their names, or a CSV of image files
and times, as a :class:`Recording` (the telemetry comes from :mod:`.telemetry_log`)."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from vlcli.errors import InputError
from vlcli.pipeline.inputs import IMAGE_SUFFIXES, is_video
from vlcli.replay.recording import FrameRef, Recording

# the last number in a file name is its time: seconds, or ms/us/ns when those letters follow
_TIME = re.compile(r"(\d+(?:\.\d+)?)(ms|us|ns|s)?(?!.*\d)", re.IGNORECASE)
_SCALE = {None: 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
FILE_COLUMNS = ("file", "image", "path", "name", "filename")
# a time column's name says its unit; the first one present is used
TIME_COLUMNS = {"t_s": 1.0, "time_s": 1.0, "t": 1.0, "time": 1.0, "timestamp_s": 1.0,
                "timestamp": 1.0, "t_ms": 1e-3, "time_ms": 1e-3, "timestamp_ms": 1e-3,
                "t_us": 1e-6, "time_us": 1e-6, "timestamp_us": 1e-6, "t_ns": 1e-9,
                "time_ns": 1e-9, "timestamp_ns": 1e-9}
EXAMPLES = 3  # files named in a skipped line


def read_video(path: Path, pad, camera, mount) -> Recording:
    import cv2

    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise InputError("cannot open as a video", source=str(path))
        fps = capture.get(cv2.CAP_PROP_FPS) or 0.0
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    finally:
        capture.release()
    if fps <= 0 or count <= 0:
        raise InputError("the video says neither its frame rate nor its length; frames "
                         "without times cannot be replayed", source=str(path))
    frames = [FrameRef(i, i / fps, video=path, video_frame=i) for i in range(count)]
    rec = Recording(str(path), "video", frames, pad, camera, mount)
    rec.used.append(f"{count} frames from {path} at {fps:g} fps (times from the video's "
                    "frame rate, from its first frame)")
    return rec


def read_images(path: Path, pad, camera, mount) -> Recording:
    """A folder (times from the names, or from the one CSV inside it) or a CSV file."""
    if path.is_file():
        listed, skipped, how = _from_csv(path)
    else:
        tables = sorted(path.glob("*.csv"))
        if len(tables) == 1:
            listed, skipped, how = _from_csv(tables[0])
            named = {p.resolve() for p, _ in listed}
            unlisted = [p.name for p in _images_in(path) if p.resolve() not in named]
            if unlisted:
                skipped.append(_some(unlisted, f"images in the folder not in {tables[0].name}"))
        else:
            listed, skipped, how = _from_names(path)
            if tables:
                skipped.append(f"{len(tables)} CSV files in the folder ("
                               f"{', '.join(t.name for t in tables[:EXAMPLES])}): none used, "
                               "times from the names; give one CSV as the argument")
    listed.sort(key=lambda item: item[1])
    frames = [FrameRef(i, t, path=p) for i, (p, t) in enumerate(listed)]
    rec = Recording(str(path), "images", frames, pad, camera, mount)
    rec.skipped.extend(skipped)
    if not frames:
        raise InputError("no image with a time to replay" + (
            " (" + "; ".join(skipped) + ")" if skipped else ""), source=str(path))
    rec.used.append(f"{len(frames)} images from {path}, {how}, "
                    f"{frames[0].t_s:.3f}-{frames[-1].t_s:.3f} s")
    return rec


def _images_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES
                  and p.is_file())


def _some(names: list[str], what: str) -> str:
    """One skipped line: how many, and the first few by name."""
    shown = ", ".join(names[:EXAMPLES]) + (", ..." if len(names) > EXAMPLES else "")
    if len(names) == 1:  # "images ..." / "rows ...": one image, one row
        first, _, rest = what.partition(" ")
        what = f"{first.removesuffix('s')} {rest}"
    return f"{len(names)} {what} ({shown}): skipped"


def _from_names(folder: Path) -> tuple[list, list[str], str]:
    images = _images_in(folder)
    if not images:
        raise InputError("no images in this folder (.png, .jpg, .tif ...) and no CSV of them",
                         source=str(folder))
    listed, untimed = [], []
    for p in images:
        match = _TIME.search(p.stem)
        if match is None:
            untimed.append(p.name)
            continue
        unit = match.group(2).lower() if match.group(2) else None
        listed.append((p, float(match.group(1)) * _SCALE[unit]))
    skipped = [_some(untimed, "images without a time in their name")] if untimed else []
    return listed, skipped, "times from their names"


def _from_csv(table: Path) -> tuple[list, list[str], str]:
    try:
        with open(table, newline="", encoding="utf-8-sig") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            fields = reader.fieldnames or []
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"cannot read the CSV: {exc}", source=str(table)) from None
    header = {c.strip().lower(): c for c in fields if c is not None}
    file_col = next((header[c] for c in FILE_COLUMNS if c in header), None)
    time_key = next((c for c in TIME_COLUMNS if c in header), None)
    if file_col is None or time_key is None:
        raise InputError(f"needs a file column ({', '.join(FILE_COLUMNS)}) and a time column "
                         f"({', '.join(TIME_COLUMNS)}; seconds unless the name ends in _ms, "
                         f"_us or _ns); its header is {', '.join(fields) or 'empty'}",
                         source=str(table))
    time_col, scale = header[time_key], TIME_COLUMNS[time_key]
    listed, untimed, missing = [], [], []
    for number, row in enumerate(rows, start=2):
        name, t = (row.get(file_col) or "").strip(), (row.get(time_col) or "").strip()
        try:
            t_s = float(t) * scale
        except ValueError:
            t_s = math.nan
        if not math.isfinite(t_s):
            untimed.append(f"line {number}: {t!r}")
            continue
        p = table.parent / name
        if not name or not p.is_file():
            missing.append(f"line {number}: {name or 'no name'}")
            continue
        listed.append((p, t_s))
    skipped = []
    if untimed:
        skipped.append(_some(untimed, f"rows of {table.name} whose {time_col} is not a time"))
    if missing:
        skipped.append(_some(missing, f"rows of {table.name} naming no file there"))
    return listed, skipped, f"times from {table.name} ({time_col})"


__all__ = ["read_video", "read_images", "is_video"]
