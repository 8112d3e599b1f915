"""What ``vl locate`` and ``vl calibrate`` (and ``vl replay``) read: the one input expander.

Each input is a file, a folder (its images and videos, in name order) or a glob. A path that
exists is taken as it is, before any glob, so ``shot[1].png`` names that file. Every file is
taken once, in the order given. A problem with one input (no such file, no match, an empty
folder, an image that does not decode, a video that does not open) is an :class:`Item` carrying
its error; what to do about it is the command's choice (locate reports it and goes on,
calibrate refuses before writing anything). Videos are read through the ``video`` camera
source, so their frames carry the video's own timestamps.
"""

from __future__ import annotations

import glob
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlcli.camera.sources import VIDEO_SUFFIXES
from vlcli.errors import InputError

IMAGE_SUFFIXES = frozenset({".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm",
                            ".ppm", ".pnm", ".pbm", ".jp2", ".exr", ".hdr", ".pic", ".sr",
                            ".ras", ".avif"})
GLOB_CHARS = frozenset("*?[")

NOT_AN_IMAGE = "cannot read as an image (corrupt, empty or not an image file)"


def is_video(path: str | Path) -> bool:
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


@dataclass(frozen=True)
class Input:
    """One file to read, or one input that names none (``error`` says why)."""

    name: str  # as the user gave it, a glob's match, or FOLDER/FILE
    path: Path | None = None
    error: str | None = None

    @property
    def video(self) -> bool:
        return self.path is not None and is_video(self.path)


@dataclass(frozen=True)
class Item:
    """One image: a file, or one frame of a video (``name`` is then ``video.mp4#frame``)."""

    name: str
    image: np.ndarray | None = None  # BGR uint8, or grey when read so
    error: str | None = None  # why it could not be read
    t_s: float | None = None  # a video frame's own time in its video, seconds
    video: str | None = None  # the video a frame came from


def expand(specs: Iterable[str]) -> list[Input]:
    """The files ``specs`` name, in order, each once; an input naming none carries an error."""
    out: list[Input] = []
    seen: set[Path] = set()

    def add(name: str, path: Path) -> None:
        key = path.resolve()
        if key not in seen:
            seen.add(key)
            out.append(Input(name, path))

    for spec in specs:
        spec = str(spec)
        path = Path(spec)
        if path.is_dir():
            found = _folder(path, spec)
            if not found:
                out.append(Input(spec, error="the folder has no images or videos"))
            for name, p in found:
                add(name, p)
        elif path.exists():
            add(spec, path)
        elif GLOB_CHARS & set(spec):
            matches = [m for m in sorted(glob.glob(spec, recursive=True)) if Path(m).is_file()]
            if not matches:
                out.append(Input(spec, error="no such file, and no file matches it as a pattern"))
            for match in matches:
                add(match, Path(match))
        else:
            out.append(Input(spec, error="no such file"))
    return out


def _folder(folder: Path, spec: str) -> list[tuple[str, Path]]:
    names = sorted(p.name for p in folder.iterdir()
                   if not p.name.startswith(".") and p.is_file()
                   and p.suffix.lower() in IMAGE_SUFFIXES | VIDEO_SUFFIXES)
    sep = "" if spec.endswith(("/", "\\")) else "/"
    return [(f"{spec}{sep}{name}", folder / name) for name in names]


def read(inputs: Iterable[Input], *, video_step: int = 1, grey: bool = False) -> Iterator[Item]:
    """Every image of ``inputs``, read in order: each image file, every ``video_step``-th frame
    of each video. An input that cannot be read gives one Item carrying its error."""
    for entry in inputs:
        if entry.error is not None:
            yield Item(entry.name, error=entry.error)
        elif entry.video:
            yield from _video(entry, video_step, grey)
        else:
            image, error = read_image(entry.path, grey=grey)
            yield Item(entry.name, image, error)


def read_all(specs: Iterable[str], **options) -> Iterator[Item]:
    """:func:`read` of :func:`expand`."""
    return read(expand(specs), **options)


def read_image(path: Path, *, grey: bool = False) -> tuple[np.ndarray | None, str | None]:
    """The decoded image, or None and why not."""
    import cv2

    try:
        data = np.fromfile(path, dtype=np.uint8)
    except OSError as exc:
        return None, f"cannot read: {exc.strerror or exc}"
    flags = cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR
    image = cv2.imdecode(data, flags) if data.size else None
    return (None, NOT_AN_IMAGE) if image is None else (image, None)


def _video(entry: Input, step: int, grey: bool) -> Iterator[Item]:
    from vlcli.camera.sources import open_source

    try:
        source = open_source(str(entry.path), source="video", option="")
    except InputError as exc:
        yield Item(entry.name, error=_reason(str(exc), str(entry.path)))
        return
    try:
        count = 0
        for frame in source:
            if frame.index % step == 0:
                image = frame.image
                if grey and image.ndim == 3:
                    from vlcli.detection.aruco import to_gray

                    image = to_gray(image)
                yield Item(f"{entry.name}#{frame.index}", image, t_s=frame.t_capture_s,
                           video=entry.name)
            count += 1
        if count == 0:
            yield Item(entry.name, error="no frames could be read from this video")
    finally:
        source.close()


def _reason(message: str, spec: str) -> str:
    return message.removeprefix(f"{spec}: ")


def video_frame_count(path: Path) -> int | None:
    """How many frames the video file holds, when it says (for progress bars)."""
    from vlcli.camera.sources import open_source

    try:
        source = open_source(str(path), source="video", option="")
    except InputError:
        return None
    try:
        return source.frame_count
    finally:
        source.close()
