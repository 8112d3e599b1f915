"""The annotated video: each frame with the first pipeline's markers, the pad's axes from its
pose, and the pose and filter state written on it.

Frames come in as the replay fuses them (:func:`vlcli.replay.run.replay`'s ``on_frame``), each
with the preview the worker process scaled down from the image it decoded for detection, so
the video costs no second decoding and is drawn at the size it is written at."""

from __future__ import annotations

import functools
import math
import queue
import string
import threading
from pathlib import Path

import numpy as np

MAX_WIDTH_PX = 960  # larger frames are scaled down (the video is for looking at)
FONT_SCALE = 0.7  # at full size; the text, lines and marks scale with the frame
LINE_STEP_PX = 26
QUEUE_FRAMES = 8  # frames waiting for the encoder (memory: that many frames)


class AnnotatedVideo:
    """``add(result, (image, scale))`` per frame in order, then ``close()`` -> frames written.
    The file appears whole under ``path`` on close (written under a temporary name); a write
    that fails raises OSError from ``add`` or ``close`` and leaves no file. Frames are encoded
    by a thread of their own (the encoder lets go of the GIL), beside the replay's filters."""

    def __init__(self, path: Path, camera, pad, fps: float, label: str):
        self.path = path
        self.camera = camera
        self.fps = fps
        self.label = label
        self.axis_m = max(0.05, 0.25 * float(max(pad.size_m)))
        self.frames = 0
        self._tmp = path.with_name(f".{path.stem}.part{path.suffix}")
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        self._error: str | None = None

    @property
    def preview(self) -> tuple[int, str, float]:
        """What the workers need to draw a frame's part before the filter
        (:func:`frame_before_filter`): the video's width, the label, the axes' length."""
        return MAX_WIDTH_PX, self.label, self.axis_m

    def add(self, res, preview) -> None:
        """``preview``: ``(image, scale)``, the frame as :func:`frame_before_filter` drew it
        (colour), or the bare scaled frame (grey: drawn whole here)."""
        import cv2

        if self._error is not None:
            raise OSError(self._error)
        image, scale = preview
        if image.ndim == 2:
            out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            draw(out, res, self.camera, self.axis_m, self.label, scale)
        else:
            out = image
            draw_state(out, res.state, scale)
        if self._thread is None:
            writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*"mp4v"),
                                     self.fps, (out.shape[1], out.shape[0]), True)
            if not writer.isOpened():
                raise OSError("the video writer did not open")
            self._queue = queue.Queue(maxsize=QUEUE_FRAMES)
            self._thread = threading.Thread(target=self._encode, args=(writer,),
                                            name="vl-replay-video", daemon=True)
            self._thread.start()
        self._queue.put(out)
        self.frames += 1

    def _encode(self, writer) -> None:
        try:
            while (image := self._queue.get()) is not None:
                if self._error is None:
                    try:
                        writer.write(image)
                    except Exception as exc:  # noqa: BLE001 - handed to add/close
                        self._error = str(exc) or type(exc).__name__
        finally:
            writer.release()

    def _stop(self) -> None:
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None

    def close(self) -> int:
        self._stop()
        if self._error is not None:
            self.abort()
            raise OSError(self._error)
        if self.frames:
            self._tmp.replace(self.path)
        return self.frames

    def abort(self) -> None:
        self._stop()
        self._tmp.unlink(missing_ok=True)
        self.frames = 0


def draw(out, res, camera, axis_m: float, label: str, scale: float = 1.0) -> None:
    """The annotations on ``out``, an image ``scale`` times the size of the frame (pixel
    coordinates from the pipeline are scaled to it); ``res`` a FrameResult."""
    draw_measured(out, res, camera, axis_m, label, scale)
    draw_state(out, res.state, scale)


def frame_before_filter(image, measured, camera, axis_m: float, label: str, scale: float):
    """The video frame (colour) with all but the filter's line, from the scaled-down image
    and the frame's Measured: what a worker process draws."""
    import cv2

    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    draw_measured(out, measured, camera, axis_m, label, scale)
    return out


def draw_measured(out, m, camera, axis_m: float, label: str, scale: float = 1.0) -> None:
    """Marker outlines, the pad's axes and the first two lines (time, frame, pose or why
    there is none) from ``m`` (a Measured or a FrameResult: detections, pose, reason)."""
    import cv2

    shift = 4  # sub-pixel coordinates: 1/16 px
    k = scale * (1 << shift)
    width = max(1, int(round(2 * scale)))
    for d in m.detections:
        c = np.asarray(d.corners_px[:4], dtype=np.float64).reshape(-1, 1, 2)
        cv2.polylines(out, [np.rint(c * k).astype(np.int32)], True, (0, 255, 0), width,
                      cv2.LINE_AA, shift)
    if m.pose is not None:
        _axes(out, camera, m.pose, axis_m, scale)
    lines = [f"t {m.t_capture_s:8.3f} s  frame {m.frame_index}  {label}"]
    if m.pose is not None:
        x, y, z = (float(v) for v in m.pose.t_pad_cam_m)
        lines.append(f"camera in pad: {x:+.3f} {y:+.3f} {z:+.3f} m")
    else:
        lines.append(m.reason or "no pose")
    _text(out, lines, scale)


def draw_state(out, s, scale: float = 1.0) -> None:
    """The third line: the filter's state."""
    p = np.asarray(s.position_ned_m, dtype=float)
    yaw = "-" if s.yaw_pad_rad is None else f"{math.degrees(s.yaw_pad_rad):+.1f} deg"
    _text(out, [("valid" if s.valid else "not valid") + f"  N {p[0]:+.3f} E {p[1]:+.3f}"
                f" D {p[2]:+.3f} m  yaw {yaw}"], scale, first=2)


def _text(out, lines: list[str], scale: float, first: int = 0) -> None:
    """White text with a black halo: the glyphs drawn once into a mask, the halo that mask
    grown by a pixel or two (putText drawn thick for a halo moves each glyph along by its
    thickness, so the two would not line up)."""
    import cv2

    font = FONT_SCALE * scale
    orgs = [(int(round(10 * scale)), int(round((28 + LINE_STEP_PX * n) * scale)))
            for n in range(first, first + len(lines))]
    grow = max(1, int(round(1.5 * scale)))
    top = max(0, orgs[0][1] - int(round(22 * scale)) - 2 * grow)  # above the first line
    height = min(out.shape[0], orgs[-1][1] + int(round(14 * scale)) + 2 * grow)
    widest_px = _widest_glyph_px(font)
    width = min(out.shape[1], orgs[0][0] + widest_px * max(map(len, lines)) + 2 * grow)
    mask = np.zeros((height - top, width), np.uint8)
    for text, (x, y) in zip(lines, orgs):
        cv2.putText(mask, text, (x, y - top), cv2.FONT_HERSHEY_SIMPLEX, font, 255, 1,
                    cv2.LINE_AA)
    halo = cv2.dilate(mask, np.ones((2 * grow + 1, 2 * grow + 1), np.uint8))
    strip = out[top:height, :width]
    kept = cv2.cvtColor(255 - halo, cv2.COLOR_GRAY2BGR)
    strip[:] = cv2.add(cv2.multiply(strip, kept, scale=1 / 255),
                       cv2.cvtColor(mask, cv2.COLOR_GRAY2BGR))


@functools.lru_cache(maxsize=8)
def _widest_glyph_px(font_scale: float) -> int:
    import cv2

    return max(cv2.getTextSize(c, cv2.FONT_HERSHEY_SIMPLEX, font_scale, 1)[0][0]
               for c in string.printable if c.isprintable())


def _axes(out, camera, pose, axis_m: float, scale: float) -> None:
    """The pad's x (red), y (green) and z (blue) axes from the pose."""
    import cv2

    R_cam_pad = np.asarray(pose.R_pad_cam, dtype=float).T
    ends = np.array([[0, 0, 0], [axis_m, 0, 0], [0, axis_m, 0], [0, 0, axis_m]], dtype=float)
    in_cam = (ends - np.asarray(pose.t_pad_cam_m, dtype=float)) @ R_cam_pad.T
    if np.any(in_cam[:, 2] <= 0):
        return
    px = camera.project(in_cam)
    if not np.all(np.isfinite(px)) or np.abs(px).max() > 1e5:
        return
    shift = 4
    q = np.rint(px * scale * (1 << shift)).astype(np.int64)
    o = (int(q[0, 0]), int(q[0, 1]))
    width = max(1, int(round(3 * scale)))
    for k, colour in ((1, (0, 0, 255)), (2, (0, 255, 0)), (3, (255, 0, 0))):
        cv2.line(out, o, (int(q[k, 0]), int(q[k, 1])), colour, width, cv2.LINE_AA, shift)
