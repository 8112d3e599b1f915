"""vl replay's frames tracked as vl land tracks them: each chunk a worker measures is a sequence
of its own, and the markers found are the whole-image search's."""

import cv2

from tests.detection.test_tracking import _descent
from vlcli.frames import CameraMount
from vlcli.replay import measure
from vlcli.replay.measure import Job, Measurer, Spec, chunks
from vlcli.replay.recording import FrameRef


def test_replay_tracks_each_chunk_and_finds_what_the_whole_image_search_finds(tmp_path):
    pad, cam, frames, _ = _descent()
    refs = []
    for f in frames:
        path = tmp_path / f"{f.index:04d}.png"
        cv2.imwrite(str(path), f.image)
        refs.append(FrameRef(f.index, f.t_capture_s, path))
    spec = [Spec("a", "aruco", "joint", "none")]
    parts = chunks([Job(r) for r in refs], size=12)
    found = {}
    for tracking in (False, True):
        with Measurer(pad, cam, CameraMount(), spec, jobs=1, tracking=tracking) as m:
            found[tracking] = [{d.marker_id for d in x.detections} for x in m.measure(parts)[0]]
            tracker = measure._WORKER["pipelines"][0].tracker
        assert (tracker is not None) == tracking
    assert found[True] == found[False]
    assert all(found[True])
    # the last chunk started with a whole-image search and tracked most of the rest
    assert 1 <= tracker.full_searches <= 6
