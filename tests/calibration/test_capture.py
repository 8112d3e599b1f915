"""Keeping frames of a moving camera: the board still, and somewhere new."""

import numpy as np
import pytest

from vlcli.calibration.capture import (
    AutoCapture,
    coverage_note,
    live_frames,
    open_live,
    outline_distance_px,
    outline_px,
)
from support.calibration_views import ViewSpec, board_pose, render_view, scenario
from vlcli.calibration.views import BoardView
from vlcli.errors import InputError
from vlcli.types import Frame
from vlcli.synth.render import project
from vlcli.synth.target import board_points_to_target

SC = scenario("charuco-seed002")


def view_at(spec: ViewSpec, jitter_px: float = 0.0, seed: int = 0, source: str = "f") -> BoardView:
    """The corners a view would show, projected exactly (no render), plus jitter."""
    board, camera = SC.board, SC.camera
    points = board.corners_board_m()
    px = project(board_points_to_target(board, points), camera, board_pose(camera, spec))
    px = px + np.random.default_rng(seed).normal(0, jitter_px, px.shape) if jitter_px else px
    return BoardView(source, camera.size, np.arange(len(points)), px, points)


def test_the_outline_follows_the_board_and_ignores_corner_order():
    view = view_at(ViewSpec(0.5, 0.5, 0.3))
    outline = outline_px(view, SC.board)
    # a homography through distorted corners: close to them, not exact
    assert np.allclose(outline[0], view.corners_px[0], atol=0.5)  # the first inner corner
    assert np.allclose(outline[2], view.corners_px[-1], atol=0.5)  # the last
    assert outline_distance_px(outline, outline[::-1]) == pytest.approx(0.0)
    moved = outline + [10.0, 0.0]
    assert outline_distance_px(outline, moved) == pytest.approx(10.0)


def test_too_few_corners_have_no_outline():
    view = view_at(ViewSpec(0.5, 0.5, 0.3))
    few = BoardView("f", view.image_size, view.ids[:4], view.corners_px[:4],
                    view.points_board_m[:4])
    assert outline_px(few, SC.board) is None


def test_a_view_is_kept_once_still_and_only_in_a_new_place():
    auto = AutoCapture(SC.board, SC.camera.size, still_px=2.0, still_frames=3, new_place=0.08)
    here, there = ViewSpec(0.4, 0.5, 0.3, 20), ViewSpec(0.65, 0.4, 0.3, -25)
    moving = [view_at(ViewSpec(0.3 + 0.02 * i, 0.5, 0.3, 20)) for i in range(5)]
    assert [auto.offer(v) for v in moving] == [False] * 5  # ~16 px a frame: never still
    still = [view_at(here, 0.3, seed=i) for i in range(4)]
    assert [auto.offer(v) for v in still] == [False, False, True, False]  # kept on the 3rd
    again = [view_at(here, 0.3, seed=10 + i) for i in range(4)]
    assert not any(auto.offer(v) for v in again)  # the same place again
    elsewhere = [view_at(there, 0.3, seed=20 + i) for i in range(3)]
    assert [auto.offer(v) for v in elsewhere] == [False, False, True]
    assert len(auto.kept) == 2


def test_losing_the_board_restarts_the_stillness_count():
    auto = AutoCapture(SC.board, SC.camera.size, still_frames=3)
    spec = ViewSpec(0.5, 0.5, 0.3, 15)
    empty = BoardView("f", SC.camera.size, np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 3)))
    offers = [view_at(spec), view_at(spec), empty, view_at(spec), view_at(spec), view_at(spec)]
    assert [auto.offer(v) for v in offers] == [False, False, False, False, False, True]


class FakeCamera:
    """A camera source: Frames, then the end of the stream."""

    def __init__(self, frames):
        self.frames = list(frames)

    def read(self):
        return self.frames.pop(0) if self.frames else None

    def __iter__(self):
        index = 0
        while (image := self.read()) is not None:
            yield Frame(image, 0.1 * index, index)
            index += 1


def test_live_capture_keeps_each_still_place_once_and_stops_when_it_has_enough():
    places = [ViewSpec(0.35, 0.4, 0.3, 20), ViewSpec(0.65, 0.6, 0.3, -20, 10)]
    stills = [render_view(SC.board, SC.camera, p, oversample=1)[0] for p in places]
    frames = [stills[0]] * 4 + [stills[1]] * 4 + [stills[0]] * 4
    kept_events = []
    kept = live_frames(FakeCamera(frames), views_wanted=5, board=SC.board,
                       on_keep=lambda n, source, note: kept_events.append((n, source, note)))
    assert [source for source, _, _ in kept] == ["live#2", "live#6"]
    assert [e[:2] for e in kept_events] == [(1, "live#2"), (2, "live#6")]
    # the coverage so far: what the views kept leave out, as the report will say it
    first, second = kept_events[0][2], kept_events[1][2]
    assert first == coverage_note([kept[0][2]]) and second == coverage_note([v for _, _, v in kept])
    assert first == "no corner yet within 15% of the right, top, bottom edge"
    assert all(view.count >= 6 for _, _, view in kept)

    enough = live_frames(FakeCamera(frames), views_wanted=1, board=SC.board)
    assert len(enough) == 1


def test_a_camera_that_cannot_be_opened_is_a_clear_error(tmp_path):
    missing = tmp_path / "no-such-stream.mp4"
    with pytest.raises(InputError, match=f"--live {missing}: no such file"):
        open_live(str(missing))


def test_ctrl_c_ends_live_capture_with_the_views_kept_so_far():
    still = render_view(SC.board, SC.camera, ViewSpec(0.4, 0.5, 0.3, 20), oversample=1)[0]

    class Interrupted(FakeCamera):
        def read(self):
            if not self.frames:
                raise KeyboardInterrupt
            return super().read()


    kept = live_frames(Interrupted([still] * 4), views_wanted=5, board=SC.board)
    assert [source for source, _, _ in kept] == ["live#2"]


def test_the_coverage_note_names_the_edges_no_kept_view_reached():
    from vlcli.calibration.views import BoardView

    def view(points):
        pts = np.array(points, dtype=float)
        return BoardView("v", (1000, 500), np.arange(len(pts)), pts, np.zeros((len(pts), 3)))

    assert coverage_note([]) == ""
    assert coverage_note([view([[500, 250]])]) == \
        "no corner yet within 15% of the left, right, top, bottom edge"
    assert coverage_note([view([[100, 50], [500, 480]])]) == \
        "no corner yet within 15% of the right edge"
    assert coverage_note([view([[100, 50], [900, 480]])]) == ""
