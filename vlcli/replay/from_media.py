"""A video file, a folder of images with their times in their names, or a CSV of image files
and times, as a :class:`Recording` (the telemetry comes from :mod:`.telemetry_log`)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

from vlcli.errors import InputError
from vlcli.pipeline.inputs import IMAGE_SUFFIXES, is_video
from vlcli.replay.recording import FrameRef, Recording

# the last number in a file name is its time: seconds, or ms/us/ns when those letters follow
_TIME = re.compile(r"(\d+(?:\.\d+)?)(ms|us|ns|s)?(?!.*\d)", re.IGNORECASE)
_SCALE = {None: 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
FILE_COLUMNS = ("file", "image", "path", "name", "filename")
TIME_COLUMNS = ("t_s", "time_s", "t", "time", "timestamp_s", "timestamp")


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
    """A folder (times from the names, or from a CSV inside it) or a CSV file."""
    if path.is_file() and path.suffix.lower() == ".csv":
        listed, skipped = _from_csv(path)
    else:
        tables = sorted(path.glob("*.csv"))
        if len(tables) == 1:
            listed, skipped = _from_csv(tables[0])
        else:
            listed, skipped = _from_names(path)
    listed.sort(key=lambda item: item[1])
    frames = [FrameRef(i, t, path=p) for i, (p, t) in enumerate(listed)]
    rec = Recording(str(path), "images", frames, pad, camera, mount)
    rec.skipped.extend(skipped)
    if not frames:
        raise InputError("no image with a time to replay" + (
            ": " + "; ".join(skipped[:3]) if skipped else ""), source=str(path))
    rec.used.append(f"{len(frames)} images from {path}")
    return rec


def _from_names(folder: Path) -> tuple[list, list[str]]:
    listed, untimed = [], []
    for p in sorted(folder.iterdir()):
        if p.suffix.lower() not in IMAGE_SUFFIXES:
            continue
        match = _TIME.search(p.stem)
        if match is None:
            untimed.append(p.name)
            continue
        unit = match.group(2).lower() if match.group(2) else None
        listed.append((p, float(match.group(1)) * _SCALE[unit]))
    skipped = []
    if untimed:
        skipped.append(f"{len(untimed)} images without a time in their name (e.g. "
                       f"{untimed[0]}): skipped")
    return listed, skipped


def _from_csv(table: Path) -> tuple[list, list[str]]:
    try:
        with open(table, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"cannot read the CSV: {exc}", source=str(table)) from None
    header = {c.strip().lower(): c for c in (rows[0].keys() if rows else [])}
    file_col = next((header[c] for c in FILE_COLUMNS if c in header), None)
    time_col = next((header[c] for c in TIME_COLUMNS if c in header), None)
    if file_col is None or time_col is None:
        raise InputError(f"needs a file column ({', '.join(FILE_COLUMNS)}) and a time column in "
                         f"seconds ({', '.join(TIME_COLUMNS)})", source=str(table))
    listed, skipped = [], []
    for number, row in enumerate(rows, start=2):
        name, t = (row.get(file_col) or "").strip(), (row.get(time_col) or "").strip()
        p = (table.parent / name)
        try:
            t_s = float(t)
        except ValueError:
            skipped.append(f"{table.name} line {number}: time {t!r} is not a number; skipped")
            continue
        if not p.is_file():
            skipped.append(f"{table.name} line {number}: {name} not found; skipped")
            continue
        listed.append((p, t_s))
    return listed, skipped


def is_image_folder(path: Path) -> bool:
    return path.is_dir() and not (path / "meta.json").is_file() and not any(
        path.glob("*.jsonl")) and any(p.suffix.lower() in IMAGE_SUFFIXES | {".csv"}
                                      for p in path.iterdir())


__all__ = ["read_video", "read_images", "is_image_folder", "is_video"]
