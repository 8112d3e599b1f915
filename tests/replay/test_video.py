"""The annotated video: drawn from the worker's scaled-down preview (the frame decoded once),
the markers where the pipeline found them, one video frame per replayed frame."""

import cv2
import numpy as np

from vlcli.pipeline.pipeline import FrameResult
from vlcli.replay.from_log import read_log
from vlcli.replay.measure import Spec, preview
from vlcli.replay.outputs import video_sink
from vlcli.replay.run import replay
from vlcli.replay.video import draw
from vlcli.types import Detection, TargetState


def _result(corners):
    det = Detection(3, np.asarray(corners, dtype=float), np.zeros((4, 3)), 0.1)
    state = TargetState(1.0, np.array([0.1, -0.2, 2.5]), np.zeros(3), np.eye(6), 0.3, 0.0, True)
    return FrameResult(7, 1.0, (det,), None, False, state, 0.01, "no pose")


def test_a_720p_preview_is_a_960_wide_copy_and_the_markers_land_where_they_were_found():
    image = np.full((720, 1280), 90, np.uint8)
    small, scale = preview(image, 960)
    assert small.shape == (540, 960) and scale == 0.75
    assert preview(image[:360, :640], 960)[1] == 1.0  # small frames stay as they are
    corners = [[800, 400], [1000, 400], [1000, 600], [800, 600]]  # full-size pixels
    out = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR)
    draw(out, _result(corners), camera=None, axis_m=0.1, label="p", scale=scale)
    green = (out[:, :, 1] > 200) & (out[:, :, 0] < 100) & (out[:, :, 2] < 100)
    ys, xs = np.nonzero(green)
    assert abs(xs.min() - 600) <= 2 and abs(xs.max() - 750) <= 2  # 800..1000 px at 3/4
    assert abs(ys.min() - 300) <= 2 and abs(ys.max() - 450) <= 2
    text = out[:80, :400]
    assert (text == 255).all(axis=2).any() and (text == 0).all(axis=2).any()  # white on black


def test_the_video_has_one_frame_for_each_replayed_frame(flight_log, tmp_path):
    rec = read_log(flight_log)
    sink = video_sink(rec, "flight", tmp_path)
    result = replay(rec, [Spec("flight", "aruco", "joint", "kf")], jobs=2, on_frame=sink,
                    video=sink.video.preview)
    assert sink.finish() == len(result.runs[0].results) > 50 and sink.error is None
    video = cv2.VideoCapture(str(tmp_path / "annotated.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == len(result.runs[0].results)
    assert (int(video.get(cv2.CAP_PROP_FRAME_WIDTH)), int(video.get(cv2.CAP_PROP_FRAME_HEIGHT))
            ) == rec.camera.size  # 640x360: under the video's width, not scaled
    video.release()
    assert not list(tmp_path.glob(".*part*"))  # the temporary name is gone
