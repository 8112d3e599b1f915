"""One stream image: the frame scaled down, annotated as the replay's video is (markers, the
pad's axes, the pose, the filter's state) with the landing's state and mode, as JPEG bytes.
Runs on the web server's thread, never the loop's."""

from __future__ import annotations

import numpy as np

from vlcli.replay.video import draw_measured, draw_state
from vlcli.web.view import Shown

MAX_WIDTH_PX = 640
JPEG_QUALITY = 70


class _Measured:
    """What :func:`~vlcli.replay.video.draw_measured` reads, from a :class:`Shown`."""

    def __init__(self, shown: Shown, camera):
        self.detections = shown.detections
        self.t_capture_s = shown.frame.t_capture_s
        self.frame_index = shown.frame.index
        # without the camera model the axes cannot be drawn: the pose is said in words
        self.pose = shown.pose if camera is not None else None
        self.reason = "no pose" if shown.state is not None else "(no pipeline result)"
        if shown.pose is not None and camera is None:
            x, y, z = (float(v) for v in shown.pose.t_pad_cam_m)
            self.reason = f"camera in pad: {x:+.3f} {y:+.3f} {z:+.3f} m"


def stream_jpeg(shown: Shown, camera, axis_m: float, max_width_px: int = MAX_WIDTH_PX,
                quality: int = JPEG_QUALITY) -> bytes:
    import cv2

    image = shown.frame.image
    h, w = image.shape[:2]
    scale = min(1.0, max_width_px / float(w))
    if scale < 1.0:
        image = cv2.resize(image, (max(1, round(w * scale)), max(1, round(h * scale))),
                           interpolation=cv2.INTER_AREA)
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    label = shown.machine_state + (f" in {shown.mode}" if shown.mode else "")
    draw_measured(out, _Measured(shown, camera), camera, axis_m, label, scale)
    if shown.state is not None:
        draw_state(out, shown.state, scale)
    ok, data = cv2.imencode(".jpg", np.ascontiguousarray(out),
                            [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("the JPEG encoder refused the frame")
    return data.tobytes()
