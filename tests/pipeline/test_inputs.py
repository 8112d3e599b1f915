"""The one input expander that locate and calibrate share: files, folders, globs, videos."""

import numpy as np
import pytest

from tests.support.media import write_video
from vlcli.pipeline.inputs import NOT_AN_IMAGE, expand, read, read_all


def write_png(path, value=128, size=(30, 20)):
    import cv2

    assert cv2.imwrite(str(path), np.full((size[1], size[0]), value, np.uint8))
    return path


def test_files_globs_and_problems_in_order(tmp_path):
    for name in ("b.png", "a.png"):
        write_png(tmp_path / name)
    (tmp_path / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    (tmp_path / "empty.jpg").write_bytes(b"")
    (tmp_path / "sub").mkdir()
    items = list(read_all([str(tmp_path / "*.png"), str(tmp_path / "missing.png"),
                           str(tmp_path / "nothing*.tif"), str(tmp_path / "sub"),
                           str(tmp_path / "empty.jpg")]))
    names = [i.name.replace(str(tmp_path) + "/", "") for i in items]
    assert names == ["a.png", "b.png", "corrupt.png", "missing.png", "nothing*.tif", "sub",
                     "empty.jpg"]
    assert [i.image.shape for i in items[:2]] == [(20, 30, 3), (20, 30, 3)]
    errors = [i.error for i in items[2:]]
    assert errors == [NOT_AN_IMAGE, "no such file",
                      "no such file, and no file matches it as a pattern",
                      "the folder has no images or videos", NOT_AN_IMAGE]


def test_a_folder_gives_its_images_and_videos_in_name_order(tmp_path):
    write_png(tmp_path / "b.png")
    write_png(tmp_path / "a.jpg")
    write_video(tmp_path / "c.avi", [0, 50])
    (tmp_path / "notes.txt").write_text("not an image")
    (tmp_path / ".hidden.png").write_bytes(b"")
    entries = expand([str(tmp_path)])
    assert [e.name for e in entries] == [f"{tmp_path}/{n}" for n in ("a.jpg", "b.png", "c.avi")]
    assert [e.video for e in entries] == [False, False, True]


def test_an_existing_path_is_taken_literally_before_any_glob(tmp_path):
    literal = write_png(tmp_path / "shot[1].png", 10)
    write_png(tmp_path / "shot1.png", 200)  # what shot[1].png matches as a glob
    (item,) = read_all([str(literal)])
    assert item.name == str(literal) and item.error is None and int(item.image.mean()) == 10
    odd = write_png(tmp_path / "a[b]*.png", 30)
    (item,) = read_all([str(odd)])
    assert item.error is None and int(item.image.mean()) == 30


def test_each_file_once_however_it_is_named(tmp_path):
    a = write_png(tmp_path / "a.png")
    entries = expand([str(a), str(tmp_path / "*.png"), str(tmp_path)])
    assert [e.name for e in entries] == [str(a)]


@pytest.mark.parametrize("suffix, fourcc", [(".avi", "MJPG"), (".mkv", "FFV1"), (".mp4", "mp4v"),
                                            (".mov", "mp4v"), (".flv", "FLV1")])
def test_a_video_gives_its_frames_with_the_videos_own_times(tmp_path, suffix, fourcc):
    path = write_video(tmp_path / f"clip{suffix}", [0, 100, 200], fps=10, fourcc=fourcc)
    items = list(read_all([str(path)]))
    assert [i.name for i in items] == [f"{path}#0", f"{path}#1", f"{path}#2"]
    assert [round(float(i.image.mean()) / 50) for i in items] == [0, 2, 4]
    assert [i.t_s for i in items] == pytest.approx([0.0, 0.1, 0.2], abs=1e-3)
    assert all(i.video == str(path) for i in items)


def test_every_nth_frame_and_grey(tmp_path):
    path = write_video(tmp_path / "clip.avi", [i * 30 for i in range(7)])
    items = list(read(expand([str(path)]), video_step=3, grey=True))
    assert [i.name for i in items] == [f"{path}#0", f"{path}#3", f"{path}#6"]
    assert items[1].image.shape == (24, 32) and abs(float(items[1].image.mean()) - 90) < 4


def test_a_video_that_does_not_open_is_one_item_with_its_error(tmp_path):
    (tmp_path / "bad.mp4").write_bytes(b"nope")
    (bad,) = read_all([str(tmp_path / "bad.mp4")])
    assert bad.image is None
    assert bad.error == "does not open as a video (corrupt or unsupported format)"
