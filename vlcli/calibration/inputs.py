"""What ``vl calibrate`` reads: image files, globs, folders of images and video files."""

from __future__ import annotations

import glob
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlcli.detection.aruco import to_gray
from vlcli.errors import InputError

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm",
                  ".pnm", ".jp2"}
VIDEO_SUFFIXES = {".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv"}


def is_video(path: Path) -> bool:
    return path.suffix.lower() in VIDEO_SUFFIXES


def expand(inputs: list[str]) -> list[Path]:
    """Files named by ``inputs`` (files, globs, folders), in order, each once."""
    paths: list[Path] = []
    for item in inputs:
        if any(ch in item for ch in "*?["):
            matches = [Path(m) for m in sorted(glob.glob(item, recursive=True))
                       if Path(m).is_file()]
            if not matches:
                raise InputError("no files match", source=item)
            paths.extend(matches)
        elif Path(item).is_dir():
            found = sorted(p for p in Path(item).iterdir()
                           if p.suffix.lower() in IMAGE_SUFFIXES | VIDEO_SUFFIXES)
            if not found:
                raise InputError("the folder has no images or videos", source=item)
            paths.extend(found)
        elif Path(item).is_file():
            paths.append(Path(item))
        else:
            raise InputError("no such file", source=item)
    seen: set[Path] = set()
    unique = []
    for p in paths:
        if p.resolve() not in seen:
            seen.add(p.resolve())
            unique.append(p)
    return unique


@dataclass(frozen=True)
class Frames:
    """The frames of ``paths``: every image, and every ``video_step``-th frame of a video.
    Iterating gives (source, grey image, the video's path or None)."""

    paths: list[Path]
    video_step: int = 5

    def estimated_count(self) -> int:
        import cv2

        total = 0
        for path in self.paths:
            if is_video(path):
                capture = cv2.VideoCapture(str(path))
                count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else 0
                capture.release()
                total += max(1, -(-count // self.video_step))
            else:
                total += 1
        return total

    def __iter__(self) -> Iterator[tuple[str, np.ndarray, str | None]]:
        for path in self.paths:
            if is_video(path):
                for source, image in video_frames(path, self.video_step):
                    yield source, image, str(path)
            else:
                yield str(path), read_image(path), None


def read_image(path: Path) -> np.ndarray:
    import cv2

    try:
        data = np.fromfile(path, dtype=np.uint8)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(path)) from None
    image = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data.size else None
    if image is None:
        raise InputError("not an image OpenCV can read", source=str(path))
    return image


def video_frames(path: Path, step: int) -> Iterator[tuple[str, np.ndarray]]:
    import cv2

    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise InputError("not a video OpenCV can open", source=str(path))
    try:
        index = 0
        any_frame = False
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            any_frame = True
            if index % step == 0:
                yield f"{path}#{index}", to_gray(frame)
            index += 1
        if not any_frame:
            raise InputError("no frames could be read from the video", source=str(path))
    finally:
        capture.release()
