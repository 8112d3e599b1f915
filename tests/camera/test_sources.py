"""The one resolver from a --source string to a camera source, and its clean errors."""

import pytest

from vlcli import plugins
from vlcli.camera.sources import CameraSource, open_source, resolve
from vlcli.errors import InputError
from vlcli.types import Frame


@pytest.fixture
def clip(tmp_path):
    from tests.support.media import write_video

    return write_video(tmp_path / "flight.avi", [0, 80, 160, 240], fps=25)


@pytest.mark.parametrize("spec, source, given", [
    ("0", "device", "0"),
    ("12", "device", "12"),
    ("/dev/video0", "v4l2", "/dev/video0"),
    ("rtsp://192.168.1.10:8554/cam", "url", "rtsp://192.168.1.10:8554/cam"),
    ("http://pi.local:8080/stream.mjpg", "url", "http://pi.local:8080/stream.mjpg"),
    ("udp://0.0.0.0:5600", "url", "udp://0.0.0.0:5600"),
    ("missing.mp4", "video", "missing.mp4"),
    ("v4l2src device=/dev/video0 ! videoconvert ! appsink", "gstreamer",
     "v4l2src device=/dev/video0 ! videoconvert ! appsink"),
    ("picamera2", "picamera2", ""),
    ("picamera2:1", "picamera2", "1"),
    ("sim", "sim", ""),
    ("sim:udpin:127.0.0.1:14551", "sim", "udpin:127.0.0.1:14551"),
    ("video:clip.weird", "video", "clip.weird"),
    ("device:2", "device", "2"),
])
def test_the_resolver_picks_the_source_for_each_form(spec, source, given):
    choice = resolve(spec)
    assert (choice.source, choice.spec) == (source, given)


def test_an_existing_file_of_any_suffix_is_a_video(tmp_path):
    path = tmp_path / "recording.bin"
    path.write_bytes(b"x")
    assert resolve(str(path)).source == "video"


@pytest.mark.parametrize("spec, message", [
    ("", "empty camera source"),
    ("nothing-here", "'nothing-here' is not a camera source: no such file; give an OpenCV index"),
])
def test_what_is_no_source_is_said_in_one_line(spec, message):
    with pytest.raises(InputError, match=message):
        resolve(spec)


def test_a_folder_is_not_a_source(tmp_path):
    with pytest.raises(InputError, match="is a folder, not a camera source"):
        resolve(str(tmp_path))


def test_a_video_file_gives_its_frames_with_the_videos_times(clip):
    with open_source(str(clip)) as source:
        assert isinstance(source, CameraSource) and not source.live
        assert source.frame_count == 4
        frames = list(source)
    assert all(isinstance(f, Frame) for f in frames)
    assert [f.index for f in frames] == [0, 1, 2, 3]
    assert [f.t_capture_s for f in frames] == pytest.approx([0.0, 0.04, 0.08, 0.12], abs=1e-6)
    assert [round(float(f.image.mean()) / 80) for f in frames] == [0, 1, 2, 3]
    assert frames[0].image.shape == (24, 32, 3)
    source.close()  # twice is fine


def test_errors_name_the_option_and_the_spec(tmp_path):
    missing = tmp_path / "gone.mp4"
    with pytest.raises(InputError) as info:
        open_source(str(missing), option="--live")
    assert str(info.value) == f"--live {missing}: no such file"


def test_a_device_that_does_not_open_is_one_clean_line(capfd):
    with pytest.raises(InputError) as info:
        open_source("97")
    assert str(info.value) == ("--source 97: no camera opens at this OpenCV index (none "
                               "attached, busy, or no permission)")
    assert capfd.readouterr().err == ""  # OpenCV's own warnings are kept quiet
    with pytest.raises(InputError, match="--source /dev/video-vl-none: no such device"):
        open_source("/dev/video-vl-none")


def test_the_video_inputs_of_locate_are_read_through_the_registered_source(tmp_path,
                                                                           monkeypatch):
    import numpy as np

    from vlcli.pipeline.inputs import read_all

    class Recorded(CameraSource):
        live = False

        def __iter__(self):
            for i in range(2):
                yield Frame(np.full((4, 4, 3), 7 * i, np.uint8), 10.0 + i, i)

    pm = plugins.get_plugin_manager(entry_points=[])

    class ThirdParty:
        @staticmethod
        @plugins.hookspecs.hookimpl
        def register_camera_sources(register):
            register("video", lambda spec, camera=None, **_: Recorded())

    pm.add(ThirdParty(), "third_party")
    monkeypatch.setattr(plugins, "_registry", plugins.collect(pm))
    path = tmp_path / "x.mp4"
    path.write_bytes(b"")
    items = list(read_all([str(path)]))
    assert [(i.name, i.t_s, int(i.image.max())) for i in items] == [
        (f"{path}#0", 10.0, 0), (f"{path}#1", 11.0, 7)]
