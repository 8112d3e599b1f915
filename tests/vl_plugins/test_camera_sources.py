"""The built-in camera sources that need what this machine may not have: GStreamer, picamera2."""

import sys
import types

import numpy as np
import pytest

from vlcli.camera.sources import open_source
from vlcli.errors import InputError


@pytest.fixture
def gst():
    from vl_plugins import gstreamer_camera

    gstreamer_camera.gstreamer_available.cache_clear()
    yield gstreamer_camera
    gstreamer_camera.gstreamer_available.cache_clear()


def test_gstreamer_unavailable_is_said_in_one_line(gst, monkeypatch):
    import cv2

    monkeypatch.setattr(cv2, "getBuildInformation",
                        lambda: "  Video I/O:\n    FFMPEG:     YES\n    GStreamer:     NO\n")
    with pytest.raises(InputError) as info:
        open_source("videotestsrc ! appsink")
    assert str(info.value).startswith("--source videotestsrc ! appsink: this OpenCV was built "
                                      "without GStreamer (pip's opencv wheels are)")
    assert "\n" not in str(info.value)


def test_gstreamer_is_read_from_the_build_information(gst, monkeypatch):
    import cv2

    monkeypatch.setattr(cv2, "getBuildInformation",
                        lambda: "    GStreamer:                   YES (1.22.0)\n")
    assert gst.gstreamer_available()


def test_a_pipeline_without_an_appsink_gets_one():
    from vl_plugins.gstreamer_camera import APPSINK, pipeline

    assert pipeline("videotestsrc !") == f"videotestsrc ! {APPSINK}"
    assert pipeline("v4l2src ! appsink") == "v4l2src ! appsink"


def test_picamera2_missing_is_said_in_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "picamera2", None)  # import picamera2 -> ImportError
    with pytest.raises(InputError) as info:
        open_source("picamera2")
    assert str(info.value) == ("--source picamera2: the picamera2 library is not installed "
                               "(Raspberry Pi OS: sudo apt install python3-picamera2)")


class FakePicamera2:
    """picamera2.Picamera2 as far as the source uses it."""

    instances = []

    def __init__(self, index):
        if index > 0:
            raise IndexError("list index out of range")
        self.index, self.calls, self.frames = index, [], 0
        FakePicamera2.instances.append(self)

    def create_video_configuration(self, main):
        return {"main": main}

    def configure(self, config):
        self.calls.append(("configure", config))

    def start(self):
        self.calls.append(("start",))

    def capture_array(self, stream):
        self.frames += 1
        w, h = self.calls[0][1]["main"]["size"]
        return np.full((h, w, 3), self.frames, np.uint8)

    def stop(self):
        self.calls.append(("stop",))

    def close(self):
        self.calls.append(("close",))


def test_picamera2_frames_at_the_camera_models_size_with_monotonic_times(monkeypatch):
    import time

    from vlcli.camera.file import load_camera

    monkeypatch.setitem(sys.modules, "picamera2", types.SimpleNamespace(Picamera2=FakePicamera2))
    camera = load_camera("seed-002").scaled(320, 180)
    before = time.monotonic()
    source = open_source("picamera2:0", camera)
    frames = [f for f, _ in zip(source, range(3))]
    source.close()
    source.close()
    fake = FakePicamera2.instances[-1]
    assert fake.calls[0] == ("configure", {"main": {"size": (320, 180), "format": "RGB888"}})
    assert fake.calls[-2:] == [("stop",), ("close",)]
    assert [f.image.shape for f in frames] == [(180, 320, 3)] * 3
    assert [int(f.image[0, 0, 0]) for f in frames] == [1, 2, 3]
    times = [f.t_capture_s for f in frames]
    assert before <= times[0] <= times[1] <= times[2] <= time.monotonic()
    with pytest.raises(InputError, match="no Raspberry Pi camera 1"):
        open_source("picamera2:1")
