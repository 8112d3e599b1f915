"""Which frames of a moving camera to keep: the board still, and somewhere new.

A view is summed up by its *outline*: where the four outer inner corners of the board land
in the image (through the homography fitted to the corners found), so position, size, roll
and tilt all move it. Distances between outlines do not depend on corner order, because a
chessboard may be found either way round.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from vlcli.pad.board import Board
from vlcli.calibration.views import MIN_CORNERS, BoardView, detect_view
from vlcli.detection.aruco import to_gray


def outline_px(view: BoardView, board: Board) -> np.ndarray | None:
    """(4, 2) image positions of the board's outer inner corners, or None if not enough seen."""
    import cv2

    if view.count < MIN_CORNERS:
        return None
    H, _ = cv2.findHomography(view.points_board_m[:, :2], view.corners_px, 0)
    if H is None:
        return None
    cx, cy = board.inner_corners
    s = board.square_m
    ends = np.array([[s, s], [cx * s, s], [cx * s, cy * s], [s, cy * s]], dtype=np.float64)
    return cv2.perspectiveTransform(ends.reshape(-1, 1, 2), H).reshape(4, 2)


def outline_distance_px(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance from each point of one outline to the nearest of the other, both ways."""
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return float((d.min(axis=1).mean() + d.min(axis=0).mean()) / 2)


@dataclass
class AutoCapture:
    """Feed it every frame's view; it says which to keep. ``still_px``: how far the outline
    may move between frames; ``still_frames``: for how many frames; ``new_place``: how far
    (as a fraction of the image diagonal) a kept view must be from every earlier one."""

    board: Board
    image_size: tuple[int, int]
    still_px: float = 2.0
    still_frames: int = 3
    new_place: float = 0.08
    kept: list[np.ndarray] = field(default_factory=list)
    _last: np.ndarray | None = None
    _still: int = 0

    def offer(self, view: BoardView) -> bool:
        outline = outline_px(view, self.board)
        if outline is None:
            self._last, self._still = None, 0
            return False
        moved = math.inf if self._last is None else outline_distance_px(outline, self._last)
        self._last = outline
        self._still = self._still + 1 if moved <= self.still_px else 1
        if self._still < self.still_frames or not self.is_new(outline):
            return False
        self.kept.append(outline)
        return True

    def is_new(self, outline: np.ndarray) -> bool:
        limit = self.new_place * math.hypot(*self.image_size)
        return all(outline_distance_px(outline, k) > limit for k in self.kept)

    def force(self, view: BoardView) -> bool:
        """Keep ``view`` whatever its place (a key press), if the board is in it."""
        outline = outline_px(view, self.board)
        if outline is None:
            return False
        self.kept.append(outline)
        return True


def open_live(spec: str):
    """The camera source for ``--live SPEC`` (any form ``--source`` takes: an OpenCV index, a
    device path, a URL, a video file, ...), opened through the camera-source plugins."""
    from vlcli.camera.sources import open_source

    return open_source(spec, option="--live")


def has_display() -> bool:
    """Whether OpenCV can open a window (headless builds, as vl installs, cannot)."""
    import cv2

    try:
        cv2.namedWindow("vl calibrate")
    except cv2.error:
        return False
    return True


def live_frames(source, *, views_wanted: int, board: Board, max_seconds: float | None = None,
                on_keep: Callable[[int, str, str], None] | None = None, display: bool = False
                ) -> list[tuple[str, np.ndarray, BoardView]]:
    """Views kept from a live camera source (an iterable of :class:`vlcli.types.Frame`),
    automatically (still, new place) and, with a display, on a key press (space keeps the
    frame, q or Esc stops). Stops at ``views_wanted``, after
    ``max_seconds``, at the end of the stream or on Ctrl-C, with the views kept so far."""
    import cv2

    kept: list[tuple[str, np.ndarray, BoardView]] = []
    auto: AutoCapture | None = None
    start = time.monotonic()
    frames = iter(source)
    try:
        while len(kept) < views_wanted:
            if max_seconds is not None and time.monotonic() - start > max_seconds:
                break
            frame = next(frames, None)
            if frame is None:
                break
            gray = to_gray(frame.image)
            name = f"live#{frame.index}"
            view = detect_view(gray, board, name)
            auto = auto or AutoCapture(board, view.image_size)
            keep = auto.offer(view)
            note = coverage_note([v for _, _, v in kept])
            key = _preview(gray, view, len(kept), views_wanted, kept, note) if display else 0xFF
            if key == ord(" ") and not keep:
                keep = auto.force(view)
            if keep:
                kept.append((name, gray, view))
                if on_keep:
                    on_keep(len(kept), name, coverage_note([v for _, _, v in kept]))
            if key in (ord("q"), 27):
                break
    except KeyboardInterrupt:
        pass
    finally:
        if display:
            cv2.destroyAllWindows()
    return kept


def coverage_note(views: list[BoardView]) -> str:
    """What the views kept so far leave out: ``no corner yet within 15% of the left, top
    edge`` (empty when every edge band has corners, or nothing was kept)."""
    from vlcli.calibration.quality import EDGE_BAND, edge_gaps

    views = [v for v in views if v.count]
    if not views:
        return ""
    w, h = views[0].image_size
    corners = np.concatenate([v.corners_px for v in views])
    gaps = edge_gaps(corners[:, 0] / w, corners[:, 1] / h)
    return f"no corner yet within {EDGE_BAND:.0%} of the {', '.join(gaps)} edge" if gaps else ""


def _preview(gray: np.ndarray, view: BoardView, kept: int, wanted: int,
             kept_views=(), note: str = "") -> int:
    """Show the frame with the corners found, those of the views kept so far (the coverage)
    and what they leave out; the key pressed (0xFF for none)."""
    import cv2

    preview = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    for _, _, old in kept_views:
        for x, y in old.corners_px:
            cv2.circle(preview, (int(round(x)), int(round(y))), 2, (200, 120, 0), -1)
    if note:
        cv2.putText(preview, note, (10, 48), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 255), 2)
    for x, y in view.corners_px:
        cv2.circle(preview, (int(round(x)), int(round(y))), 3, (0, 200, 0), -1)
    cv2.putText(preview, f"{kept}/{wanted} views  space: keep  q: done", (10, 24),
                cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 255), 2)
    cv2.imshow("vl calibrate", preview)
    return cv2.waitKey(1) & 0xFF
