"""Detection and estimation over many frames, in parallel: the per-frame part of
:class:`vlcli.pipeline.pipeline.Pipeline` (:meth:`~vlcli.pipeline.pipeline.Pipeline.measure`), one
pipeline object per plugin combination in each worker process. Frames that share a detector
are detected once. Images are read in the workers (a video in contiguous chunks), so only
file names and results cross between processes, and, when asked for (the annotated video), a
copy of each image scaled down to a preview width: the frame is decoded once, not again in the
main process. The previews go through a file per chunk in a scratch directory (in memory where
/dev/shm is), not through the result pipe: megabytes down a pipe take one context switch per
64 kB, which on a busy machine costs more than the decoding they save. At most a few chunks
are in flight at a time, so results wait only as long as the caller is behind."""

from __future__ import annotations

import multiprocessing
import os
import shutil
import tempfile
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator

import numpy as np

from vlcli.pipeline.pipeline import Measured, Pipeline
from vlcli.replay.recording import FrameRef
from vlcli.types import Frame

CHUNK_FRAMES = 24
CHUNKS_IN_FLIGHT_PER_JOB = 3  # enough to keep every worker busy while the caller catches up


@dataclass(frozen=True)
class Spec:
    """One pipeline to replay: its label and its plugins."""

    label: str
    detector: str
    estimator: str
    filter: str


@dataclass(frozen=True)
class Job:
    ref: FrameRef
    attitude: object = None  # the estimator's prior
    detections: tuple | None = None  # per spec, from an earlier pass
    velocity_ned_mps: tuple | None = None  # the vehicle's (a rolling shutter's correction)


@dataclass(frozen=True)
class WrongSize:
    """In place of a frame's :class:`Measured`: the image is not the camera model's size, so
    it is not measured (the model's intrinsics do not hold for it)."""

    width_px: int
    height_px: int


def default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def chunks(jobs: list[Job], size: int = CHUNK_FRAMES) -> list[list[Job]]:
    """Consecutive runs of frames (a video is read forward within one)."""
    return [jobs[i:i + size] for i in range(0, len(jobs), size)]


class Measurer:
    """``measure(chunks, done)`` -> one list of :class:`Measured` per spec, frames in order.
    ``jobs`` > 1 runs that many worker processes."""

    def __init__(self, pad, camera, mount, specs: list[Spec], jobs: int = 1,
                 tracking: bool = False):
        self.args = (pad, camera, mount, specs, tracking)
        self.specs = specs
        self.jobs = max(1, int(jobs))
        self._pool = None
        if self.jobs > 1:
            # not fork: a process that has run OpenCV's or the link's threads may hold their
            # locks at the fork, and the child would wait on them for ever
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods
                                              else "spawn")
            if "forkserver" in methods:
                ctx.set_forkserver_preload(["vlcli.replay.measure", "cv2", "numpy"])
            self._pool = ProcessPoolExecutor(self.jobs, mp_context=ctx, initializer=_init,
                                             initargs=self.args)
            for f in [self._pool.submit(_ping) for _ in range(self.jobs)]:
                f.result()  # workers up before any progress is shown
        else:
            _init(*self.args)

    def measure(self, parts: list[list[Job]], done=None) -> list[list[Measured | None]]:
        out: list[list[Measured | None]] = [[] for _ in self.specs]
        for part, got, _ in self.stream(parts):
            for per_spec in got:
                for i, m in enumerate(per_spec):
                    out[i].append(m)
            if done is not None:
                done(len(part))
        return out

    def stream(self, parts: list[list[Job]], video: tuple | None = None
               ) -> Iterator[tuple[list[Job], list[list[Measured | None]], list]]:
        """``(part, per job per spec Measured or None, previews)`` for each part, in order.
        With ``video`` (:attr:`vlcli.replay.video.AnnotatedVideo.preview`) each preview is
        ``(image, scale)``: the frame scaled down to at most the video's width (``scale`` its
        size over the frame's) with the first pipeline's part of the annotations drawn, None
        when unreadable; without, previews is []."""
        scratch = _scratch_dir() if video is not None else None
        args = None if scratch is None else (str(scratch), *video)
        try:
            if self._pool is None:
                for part in parts:
                    yield _collected(part, _measure_chunk(part, args))
                return
            pending: deque = deque()
            queued = iter(parts)
            for part in queued:
                pending.append((part, self._pool.submit(_measure_chunk, part, args)))
                if len(pending) >= CHUNKS_IN_FLIGHT_PER_JOB * self.jobs:
                    break
            try:
                while pending:
                    part, future = pending.popleft()
                    got = future.result()
                    nxt = next(queued, None)
                    if nxt is not None:
                        pending.append((nxt, self._pool.submit(_measure_chunk, nxt, args)))
                    yield _collected(part, got)
            finally:
                for _, future in pending:
                    future.cancel()
                for _, future in pending:  # a running chunk may still write its file
                    if not future.cancelled():
                        try:
                            future.result()
                        except Exception:  # noqa: BLE001 - reported by the caller's result
                            pass
        finally:
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


_WORKER: dict = {}


def _ping() -> bool:
    return True


def _init(pad, camera, mount, specs, tracking: bool = False) -> None:
    import cv2

    if multiprocessing.parent_process() is not None:
        cv2.setNumThreads(1)  # the processes are the parallelism
    # no filter: measure() never uses it, and a filter's imports cost every worker its start
    _WORKER["pipelines"] = [Pipeline.from_plugins(pad, camera, mount, detector=s.detector,
                                                  estimator=s.estimator, filter=None,
                                                  tracking=tracking)
                            for s in specs]
    _WORKER["detectors"] = [s.detector for s in specs]
    _WORKER["camera"] = camera


def _measure_chunk(part: list[Job], preview_args: tuple | None = None):
    """Per job, per spec: the Measured, None when the image could not be read, or
    :class:`WrongSize`; and, with
    ``preview_args`` (scratch directory, then :attr:`AnnotatedVideo.preview
    <vlcli.replay.video.AnnotatedVideo.preview>`), where each video frame is in the chunk's
    file."""
    pipelines, detectors = _WORKER["pipelines"], _WORKER["detectors"]
    size = _WORKER["camera"].size
    for p in pipelines:  # a chunk is a sequence of its own (the worker's last may be anywhere)
        p.reset_tracking()
    out, images = [], []
    for job, image in zip(part, read_images([j.ref for j in part])):
        if image is None or (size is not None and image.shape[1::-1] != size):
            out.append([None if image is None else WrongSize(*image.shape[1::-1])]
                       * len(pipelines))
            images.append(None)
            continue
        frame = Frame(image, job.ref.t_s, job.ref.index)
        found: dict[str, tuple] = {}
        row = []
        for i, (p, det) in enumerate(zip(pipelines, detectors)):
            given = job.detections[i] if job.detections is not None else found.get(det)
            m = p.measure(frame, job.attitude, detections=given,
                          velocity_ned_mps=job.velocity_ned_mps)
            if det not in found:
                found[det] = m.detections
            row.append(m)
        out.append(row)
        if preview_args is not None:
            images.append(_video_frame(image, row[0], preview_args[1:]))
    if preview_args is None:
        return out, None
    return out, _write_previews(Path(preview_args[0]) / f"{part[0].ref.index}.raw", images)


def _video_frame(image, measured: Measured, video: tuple):
    """The annotated video's frame without the filter's line (drawn here, beside the
    detection, rather than in the one main process), and its scale."""
    from vlcli.replay.video import frame_before_filter

    width_px, label, axis_m = video
    small, scale = preview(image, width_px)
    return frame_before_filter(small, measured, _WORKER["camera"], axis_m, label, scale), scale


def _write_previews(path: Path, images: list) -> tuple[str, list]:
    """The images' bytes one after another in ``path``; ``(path, [(offset, shape, dtype,
    scale) or None])``."""
    layout, offset = [], 0
    with open(path, "wb") as f:
        for item in images:
            if item is None:
                layout.append(None)
                continue
            image, scale = item
            image = np.ascontiguousarray(image)
            f.write(image.data)
            layout.append((offset, image.shape, image.dtype.str, scale))
            offset += image.nbytes
    return str(path), layout


def _collected(part: list[Job], got) -> tuple[list[Job], list, list]:
    """A chunk's result with its previews read back (and their file removed)."""
    rows, where = got
    if where is None:
        return part, rows, []
    path, layout = where
    data = np.fromfile(path, dtype=np.uint8)
    os.unlink(path)
    previews = []
    for item in layout:
        if item is None:
            previews.append(None)
            continue
        offset, shape, dtype, scale = item
        n = int(np.prod(shape)) * np.dtype(dtype).itemsize
        previews.append((data[offset:offset + n].view(dtype).reshape(shape), scale))
    return part, rows, previews


def _scratch_dir() -> Path:
    shm = Path("/dev/shm")
    base = str(shm) if shm.is_dir() and os.access(shm, os.W_OK) else None
    return Path(tempfile.mkdtemp(prefix="vl-replay-", dir=base))


def preview(image, width_px: int):
    """``(image, scale)``: the image scaled down to at most ``width_px`` (bilinear: for
    the video's 3/4 it looks as area averaging does, at a third of the cost)."""
    import cv2

    w = image.shape[1]
    if w <= width_px:
        return image, 1.0
    scale = width_px / w
    return cv2.resize(image, (width_px, int(round(image.shape[0] * scale))),
                      interpolation=cv2.INTER_LINEAR), scale


def read_images(refs: list[FrameRef]):
    """The image of each ref (None when unreadable); a video is opened once per call and read
    forward from the first frame asked for."""
    import cv2

    capture, position = None, -1
    try:
        for ref in refs:
            if ref.path is not None:
                yield cv2.imread(str(ref.path), cv2.IMREAD_UNCHANGED)
                continue
            if capture is None:
                capture = cv2.VideoCapture(str(ref.video))
                if ref.video_frame:
                    capture.set(cv2.CAP_PROP_POS_FRAMES, ref.video_frame)
                position = ref.video_frame
            image = None
            while position <= ref.video_frame:
                ok, image = capture.read()
                position += 1
                if not ok:
                    image = None
                    break
            yield image
    finally:
        if capture is not None:
            capture.release()


def with_times(jobs: list[Job], offset_s: float) -> list[Job]:
    return [replace(j, ref=replace(j.ref, t_s=j.ref.t_s + offset_s)) for j in jobs]
