"""The annotated video: each frame with the first pipeline's markers, the pad's axes from its
pose, and the pose and filter state written on it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vlcli.replay.measure import read_images
from vlcli.replay.run import PipelineRun

MAX_WIDTH_PX = 960  # larger frames are scaled down (the video is for looking at)


def write_video(path: Path, run: PipelineRun, camera, pad, fps: float) -> int:
    """Frames written."""
    import cv2

    writer = None
    n = 0
    axis_m = max(0.05, 0.25 * float(max(pad.size_m)))
    tmp = path.with_name(f".{path.stem}.part{path.suffix}")
    try:
        for ref, res, image in zip(run.refs, run.results, read_images(run.refs)):
            if image is None:
                continue
            out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
            for d in res.detections:
                c = np.asarray(d.corners_px[:4], dtype=np.float32).reshape(-1, 1, 2)
                cv2.polylines(out, [np.rint(c).astype(np.int32)], True, (0, 255, 0), 2)
            if res.pose is not None:
                _axes(out, camera, res.pose, axis_m)
            s = res.state
            lines = [f"t {res.t_capture_s:8.3f} s  frame {res.frame_index}  "
                     f"{run.spec.label}"]
            if res.pose is not None:
                x, y, z = (float(v) for v in res.pose.t_pad_cam_m)
                lines.append(f"camera in pad: {x:+.3f} {y:+.3f} {z:+.3f} m")
            else:
                lines.append(res.reason or "no pose")
            p = np.asarray(s.position_ned_m, dtype=float)
            yaw = "-" if s.yaw_pad_rad is None else f"{math.degrees(s.yaw_pad_rad):+.1f} deg"
            lines.append(("valid" if s.valid else "not valid") + f"  N {p[0]:+.3f} E {p[1]:+.3f}"
                         f" D {p[2]:+.3f} m  yaw {yaw}")
            for k, text in enumerate(lines):
                org = (10, 28 + 26 * k)
                cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 4,
                            cv2.LINE_AA)
                cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 1,
                            cv2.LINE_AA)
            if out.shape[1] > MAX_WIDTH_PX:
                scale = MAX_WIDTH_PX / out.shape[1]
                out = cv2.resize(out, (MAX_WIDTH_PX, int(round(out.shape[0] * scale))),
                                 interpolation=cv2.INTER_AREA)
            if writer is None:
                writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                         (out.shape[1], out.shape[0]), True)
                if not writer.isOpened():
                    raise OSError("the video writer did not open")
            writer.write(out)
            n += 1
    finally:
        if writer is not None:
            writer.release()
    if n:
        tmp.replace(path)
    else:
        tmp.unlink(missing_ok=True)
    return n


def _axes(out, camera, pose, axis_m: float) -> None:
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
    o = tuple(int(v) for v in np.rint(px[0]))
    for k, colour in ((1, (0, 0, 255)), (2, (0, 255, 0)), (3, (255, 0, 0))):
        cv2.line(out, o, tuple(int(v) for v in np.rint(px[k])), colour, 3, cv2.LINE_AA)
