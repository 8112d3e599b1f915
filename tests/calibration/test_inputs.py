"""Calibrate's use of the input expander: a bad input refuses the run, naming it."""

import numpy as np
import pytest

from vlcli.calibration.inputs import Frames, expand
from vlcli.errors import InputError


def write_png(path, value=128, size=(40, 30)):
    import cv2

    assert cv2.imwrite(str(path), np.full((size[1], size[0]), value, np.uint8))
    return path


def test_files_globs_and_folders_expand_in_order_each_once(tmp_path):
    a, b = write_png(tmp_path / "a.png"), write_png(tmp_path / "b.png")
    (tmp_path / "notes.txt").write_text("not an image")
    sub = tmp_path / "more"
    sub.mkdir()
    c = write_png(sub / "c.jpg")
    got = expand([str(b), str(tmp_path / "*.png"), str(sub)])
    assert [e.path for e in got] == [b, a, c]


@pytest.mark.parametrize("name, message", [("missing.png", "no such file"),
                                           ("*.jpeg", "no file matches")])
def test_missing_inputs_are_named(tmp_path, name, message):
    with pytest.raises(InputError, match=message) as info:
        expand([str(tmp_path / name)])
    assert info.value.source == str(tmp_path / name)


def test_every_missing_input_is_named_at_once(tmp_path):
    with pytest.raises(InputError, match="2 problems: .*x.png: no such file; .*y.png: no such"):
        expand([str(tmp_path / "x.png"), str(tmp_path / "y.png")])


def test_an_empty_folder_is_refused(tmp_path):
    with pytest.raises(InputError, match="no images or videos"):
        expand([str(tmp_path)])


def test_a_file_that_is_not_an_image_is_named(tmp_path):
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG not really")
    with pytest.raises(InputError, match="cannot read as an image") as info:
        list(Frames(expand([str(bad)])))
    assert info.value.source == str(bad)


def test_images_are_read_grey(tmp_path):
    import cv2

    path = tmp_path / "colour.png"
    cv2.imwrite(str(path), np.dstack([np.full((30, 40), v, np.uint8) for v in (10, 20, 30)]))
    ((source, image, video),) = list(Frames(expand([str(path)])))
    assert image.shape == (30, 40) and image.dtype == np.uint8 and video is None


def test_a_video_gives_every_nth_frame(tmp_path):
    import cv2

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48), False)
    assert writer.isOpened()
    for i in range(7):
        writer.write(np.full((48, 64), i * 30, np.uint8))
    writer.release()
    frames = Frames(expand([str(path)]), video_step=3)
    got = list(frames)
    assert [source for source, _, _ in got] == [f"{path}#0", f"{path}#3", f"{path}#6"]
    assert all(video == str(path) and image.shape == (48, 64) for _, image, video in got)
    assert abs(float(got[1][1].mean()) - 90) < 4  # the fourth frame's grey level
    assert frames.estimated_count() == 3


def test_a_video_that_cannot_be_opened_is_named(tmp_path):
    path = tmp_path / "clip.mp4"
    path.write_bytes(b"not a video")
    with pytest.raises(InputError, match="does not open as a video") as info:
        list(Frames(expand([str(path)])))
    assert info.value.source == str(path)


def test_a_ts_video_and_a_bracketed_name_are_calibration_inputs(tmp_path):
    from tests.support.media import write_video

    literal = write_png(tmp_path / "view[1].png")
    clip = write_video(tmp_path / "clip.ts", [0, 60, 120], fourcc="MPG2")
    entries = expand([str(literal), str(clip)])
    assert [e.name for e in entries] == [str(literal), str(clip)] and entries[1].video
