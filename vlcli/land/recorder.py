"""The flight recorder: a :class:`~vlcli.land.events.Sink` that writes a log directory
(docs/logs.md) which stays readable whatever moment the process dies at.

Every JSON line goes to the operating system in one unbuffered write, so a kill leaves at
most the last line of a stream cut short (the reader, :mod:`vlcli.land.log`, skips it and
says so). Frame images are encoded and written by one background thread fed through a bounded
queue: when the queue is full the frame is dropped, counted and listed as dropped, and the
flight loop never waits. An image is written under a temporary name and renamed, and its
index line follows the rename, so every indexed frame is a whole file.

Nothing here raises into the flight loop once recording has started: a full disk or an
unwritable value is warned about once and counted, and the flight goes on.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import queue
import re
import threading
import warnings
from pathlib import Path
from typing import Any, BinaryIO

from vlcli.atomic import atomic_write
from vlcli.errors import InputError
from vlcli.land.jsonable import dumps, to_json
from vlcli.land.events import Event, Status
from vlcli.types import Frame

FORMAT = "vl-log"
VERSION = 1
FRAME_FORMATS = {"png": ".png", "jpg": ".jpg"}
STREAM_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
RESERVED_STREAMS = {"frames", "events", "status"}  # written by the recorder itself
DEFAULT_QUEUE_FRAMES = 32


def utc_stamp(now: _dt.datetime | None = None) -> str:
    """``2026-12-15T19-04-05Z``: a UTC time that is a valid file name everywhere."""
    now = now or _dt.datetime.now(_dt.timezone.utc)
    return now.astimezone(_dt.timezone.utc).strftime("%Y-%m-%dT%H-%M-%SZ")


def default_log_dir(root: str | Path = "runs", now: _dt.datetime | None = None) -> Path:
    """``runs/<UTC time>/``; ``-2``, ``-3``... appended when a run already took that second."""
    base = Path(root) / utc_stamp(now)
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


class Recorder:
    """Records one run into ``log_dir`` (created; refused if it already holds anything).

    ``config`` is the run's configuration (JSON-ready or dataclasses); ``pad`` and ``camera``
    the models used, written out as ``pad.yaml`` and ``camera.yaml`` so that the log is
    complete without the files they came from. ``frame_format`` is ``"png"`` (lossless: a
    replay sees exactly the pixels the flight saw) or ``"jpg"`` (faster to encode and smaller, lossy;
    bench/recorder.py).
    ``queue_frames`` bounds the frames waiting to be written (memory: that many images).
    """

    def __init__(self, log_dir: str | Path, *, config: dict | None = None, pad=None, camera=None,
                 sim: bool = False, frame_format: str = "png", jpeg_quality: int = 95,
                 queue_frames: int = DEFAULT_QUEUE_FRAMES, now: _dt.datetime | None = None):
        if frame_format not in FRAME_FORMATS:
            raise InputError(f"unknown frame format {frame_format!r} (png or jpg)")
        self.path = Path(log_dir)
        self.frame_format = frame_format
        self._params = _encode_params(frame_format, jpeg_quality)
        self._lock = threading.Lock()
        self._files: dict[str, BinaryIO] = {}
        self._lines: dict[str, int] = {}
        self._closed = False
        self._warned: set[str] = set()
        self.errors: list[str] = []
        self.stopped_by: dict | None = None
        self.frames_written = self.frames_dropped = self.frames_failed = 0
        created = self._make_dir()
        try:
            self._write_header(config, pad, camera, sim, frame_format, now)
        except BaseException:
            self._remove_header(created)  # a refused run leaves nothing behind
            raise
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, int(queue_frames)))
        self._writer = threading.Thread(target=self._write_frames, name="vl-recorder-frames",
                                        daemon=True)
        self._writer.start()

    # --- Sink -----------------------------------------------------------------------------

    def event(self, event: Event) -> None:
        self._line("events", event.t_s, event)
        cause = event.data.get("cause") if event.kind == "abort" else None
        if cause is not None and self.stopped_by is None:
            # what ended the run early: end.json says so (docs/logs.md)
            self.stopped_by = {"cause": cause, "reason": event.reason}
            if cause not in ("signal", "abort"):  # asked for: not an error
                self.errors.append(event.reason)

    def status(self, status: Status) -> None:
        self._line("status", status.t_s, status)

    def record(self, stream: str, t_s: float, item: Any) -> None:
        if not STREAM_NAME.match(stream) or stream in RESERVED_STREAMS:
            self._warn(f"stream:{stream}", f"recorder: stream name {stream!r} refused "
                       "(lower-case letters, digits and _; not frames, events or status)")
            return
        if stream == "truth":  # frame() has written it, with the frame's index
            return
        self._line(stream, t_s, item)

    def frame(self, frame: Frame) -> None:
        """Queues the image for writing (the image must not change afterwards: frames are
        immutable in the pipeline); a simulator's ``Frame.truth`` goes to truth.jsonl now."""
        if self._closed:
            return
        if frame.truth:
            self._line("truth", frame.t_capture_s, {"frame": frame.index, **frame.truth})
        try:
            self._queue.put_nowait(frame)
        except queue.Full:
            self.frames_dropped += 1
            self._line("frames", frame.t_capture_s, {
                "index": frame.index, "file": None, "dropped": "writer queue full"})

    def close(self) -> None:
        """Writes the queued frames, closes every stream and writes ``end.json`` (a log
        without it was cut short). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(None)
        self._writer.join()
        with self._lock:
            for f in self._files.values():
                try:
                    f.close()
                except OSError:
                    pass
            self._files.clear()
        try:
            self._write_json("end.json", {
                "closed_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "frames_written": self.frames_written, "frames_dropped": self.frames_dropped,
                "frames_failed": self.frames_failed, "lines": dict(self._lines),
                "errors": self.errors, "stopped_by": self.stopped_by})
        except InputError as exc:
            self._warn("end", f"recorder: {exc}")

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------------

    def _write_header(self, config, pad, camera, sim, frame_format, now) -> None:
        started = now or _dt.datetime.now(_dt.timezone.utc)
        self._write_json("meta.json", {
            "format": FORMAT, "version": VERSION, "vl_version": _vl_version(),
            "started_utc": started.astimezone(_dt.timezone.utc).isoformat(timespec="seconds"),
            "frame_format": frame_format, "sim": bool(sim)})
        self._write_json("config.json", config or {})
        self.write_models(pad, camera)
        (self.path / "frames").mkdir()

    def write_models(self, pad=None, camera=None) -> None:
        """Writes pad.yaml and camera.yaml (whole files, replaced if written before), for a
        loop that knows its models only once its camera is open."""
        if pad is not None:
            from vlcli.pad.file import dump_pad

            text = dump_pad(pad)
            atomic_write(self.path / "pad.yaml", lambda p: p.write_text(text, encoding="utf-8"))
        if camera is not None:
            from vlcli.camera.file import save_camera

            save_camera(camera, self.path / "camera.yaml", "ros")

    def _remove_header(self, created: bool) -> None:
        for name in ("meta.json", "config.json", "pad.yaml", "camera.yaml"):
            (self.path / name).unlink(missing_ok=True)
        for path in ([self.path / "frames"] + ([self.path] if created else [])):
            try:
                path.rmdir()
            except OSError:
                pass

    def _make_dir(self) -> bool:
        """Creates the log directory (True) or checks that the existing one is empty."""
        path = self.path
        if path.exists() and not path.is_dir():
            raise InputError("exists and is not a directory", source=str(path), field="--log-dir")
        if path.is_dir() and any(path.iterdir()):
            raise InputError("already holds files; a log needs a new or empty directory",
                             source=str(path), field="--log-dir")
        existed = path.is_dir()
        try:
            path.mkdir(parents=True, exist_ok=True)
            return not existed
        except OSError as exc:
            raise InputError(f"cannot create the log directory: {exc.strerror}",
                             source=str(path), field="--log-dir") from None

    def _write_json(self, name: str, value: Any) -> None:
        text = json.dumps(to_json(value), indent=2, allow_nan=False) + "\n"
        atomic_write(self.path / name, lambda p: p.write_text(text, encoding="utf-8"))

    def _line(self, stream: str, t_s: float, item: Any) -> None:
        try:
            line = (dumps({"t_s": t_s, "value": item}) + "\n").encode("utf-8")
        except (TypeError, ValueError) as exc:
            self._warn(f"encode:{stream}", f"recorder: {stream}: {exc}; such items are skipped")
            return
        with self._lock:
            if self._closed and stream != "frames":
                return
            try:
                f = self._files.get(stream)
                if f is None:
                    # unbuffered: each line is one write() system call, whole or not at all
                    f = self._files[stream] = open(self.path / f"{stream}.jsonl", "ab",
                                                   buffering=0)
                if f.write(line) != len(line):
                    raise OSError(28, "short write (disk full?)")
                self._lines[stream] = self._lines.get(stream, 0) + 1
            except OSError as exc:
                self._warn(f"io:{stream}", f"recorder: cannot write {stream}.jsonl: "
                           f"{exc.strerror or exc}; the flight goes on")

    def _write_frames(self) -> None:
        import cv2

        ext = FRAME_FORMATS[self.frame_format]
        while True:
            frame = self._queue.get()
            if frame is None:
                return
            name = f"frames/{frame.index:06d}{ext}"
            tmp = self.path / f"frames/.{frame.index:06d}{ext}.part"
            try:
                ok, data = cv2.imencode(ext, frame.image, self._params)
                if not ok:
                    raise ValueError("the image encoder refused the frame")
                with open(tmp, "wb") as f:
                    f.write(data.tobytes())
                os.replace(tmp, self.path / name)
            except (OSError, ValueError, cv2.error) as exc:
                self.frames_failed += 1
                self._warn("frames", f"recorder: cannot write {name}: "
                           f"{getattr(exc, 'strerror', None) or exc}; the flight goes on")
                try:
                    tmp.unlink(missing_ok=True)
                except OSError:
                    pass
                continue
            self.frames_written += 1
            shape = frame.image.shape
            self._line("frames", frame.t_capture_s, {
                "index": frame.index, "file": name, "width": int(shape[1]),
                "height": int(shape[0]), "channels": int(shape[2]) if len(shape) == 3 else 1})

    def _warn(self, key: str, message: str) -> None:
        if key in self._warned:
            return
        self._warned.add(key)
        self.errors.append(message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)


def _encode_params(frame_format: str, jpeg_quality: int) -> list[int]:
    import cv2

    if frame_format == "png":
        # Lossless whatever the settings. Run-length matches after the "up" row filter: on a
        # camera's noisy frames 6 % larger than the default filters with Huffman-only coding,
        # but 40 % faster to encode and 30 % faster to decode; on flat (synthetic) frames a
        # tenth of the size and 3-5x faster both ways (docs/performance.md, Recorder).
        params = [cv2.IMWRITE_PNG_COMPRESSION, 1,
                  cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]
        if hasattr(cv2, "IMWRITE_PNG_FILTER"):  # OpenCV >= 4.10
            params += [cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_UP]
        return params
    return [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)]


def _vl_version() -> str:
    from vlcli import __version__

    return __version__
