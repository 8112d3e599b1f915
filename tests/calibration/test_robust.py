"""Unusable views are set aside and an outlier view is rejected, with the reason."""

import numpy as np

from vlcli.calibration.robust import RejectionRule, calibrate_views, usable_views
from support.calibration_views import render_set, scenario, wobble
from vlcli.calibration.views import BoardView, detect_view


def _view(source, ids, board):
    ids = np.asarray(ids, dtype=int)
    points = board.corners_board_m()[ids]
    return BoardView(source, (800, 450), ids, points[:, :2] * 1000 + 50, points)


def test_views_without_enough_corners_or_on_one_line_are_set_aside_with_the_reason():
    board = scenario("charuco-seed002").board  # 6x4 inner corners, ids row by row
    views = [_view("none.png", [], board), _view("few.png", [0, 1, 6, 7], board),
             _view("line.png", [0, 1, 2, 3, 4, 5], board),
             _view("good.png", [0, 1, 2, 6, 7, 8, 12], board)]
    kept, rejected = usable_views(views)
    assert [v.source for v in kept] == ["good.png"]
    reasons = {r.source: (r.kind, r.reason) for r in rejected}
    assert reasons["none.png"] == ("no board", "no board found")
    assert reasons["few.png"][0] == "too few corners" and "only 4 corners" in reasons["few.png"][1]
    assert reasons["line.png"][0] == "corners on one line"


def test_the_rejection_limit_is_well_above_the_median():
    rule = RejectionRule(factor=3.0, margin_px=0.5)
    assert rule.limit_px(np.array([0.1, 0.1, 0.2])) == 0.6
    assert rule.limit_px(np.array([1.0, 1.0, 1.0])) == 3.0


def test_a_bent_view_is_rejected_and_the_rest_give_the_camera():
    sc = scenario("charuco-seed002")
    renders = render_set(sc.board, sc.camera, sc.specs)
    views = [detect_view(image, sc.board, f"view{i}.png") for i, (image, _) in enumerate(renders)]
    views[5] = detect_view(wobble(renders[5][0], amplitude_px=4.0), sc.board, "bent.png")
    assert views[5].count >= 6

    robust = calibrate_views(views, "pinhole", rule=RejectionRule())
    assert [(r.source, r.kind) for r in robust.rejected] == [("bent.png", "outlier")]
    assert "reprojection error" in robust.rejected[0].reason
    assert robust.rejected[0].rms_px > robust.limit_px
    assert len(robust.views) == len(views) - 1
    assert robust.solution.per_view_rms_px.max() <= robust.limit_px

    everything = calibrate_views(views, "pinhole", rule=None)
    assert everything.rejected == [] and len(everything.views) == len(views)

    def fx_error(cal):
        return abs(cal.solution.camera.fx - sc.camera.fx) / sc.camera.fx

    assert fx_error(robust) < 0.003
    assert fx_error(robust) < fx_error(everything)
    assert robust.solution.rms_px < everything.solution.rms_px / 2


def test_single_bad_corners_are_dropped_by_name_and_the_views_kept():
    """Three corners knocked 3 px off (a glint, a mis-detection) in views that are otherwise
    fine: those corners go, their views stay, and the camera comes out as from clean data."""
    from support.calibration_views import WIDE_CAMERA
    from support.uncertainty_truth import grid_set

    truth = grid_set(WIDE_CAMERA, 12, 0.1, 4)
    views = truth.views()
    bad = {(2, 7), (2, 30), (9, 55)}
    for v, i in bad:
        views[v].corners_px[i] += (3.0, -2.0)
    robust = calibrate_views(views, "pinhole", rule=RejectionRule())
    assert robust.rejected == []
    assert {(d.source, d.corner_id) for d in robust.dropped} == {
        (f"view{v:02d}.png", i) for v, i in bad}
    assert all(d.residual_px > d.limit_px >= 0.25 for d in robust.dropped)
    assert 0.25 <= robust.corner_limit_px < 1.0
    assert [v.count for v in robust.views] == [70 - sum(1 for b, _ in bad if b == k)
                                                for k in range(12)]
    kept = calibrate_views(views, "pinhole", rule=None)
    assert kept.dropped == []
    assert robust.solution.rms_px < 0.16 < kept.solution.rms_px


def test_a_view_left_with_too_few_corners_is_rejected_saying_why():
    from support.calibration_views import WIDE_CAMERA
    from support.uncertainty_truth import grid_set

    from vlcli.calibration.views import BoardView

    views = grid_set(WIDE_CAMERA, 10, 0.1, 5).views()
    v = views[3]
    keep = [0, 9, 33, 36, 60, 69]  # six corners spread over the board: the fewest a view has
    views[3] = BoardView(v.source, v.image_size, v.ids[keep], v.corners_px[keep] + 0.0,
                         v.points_board_m[keep])
    views[3].corners_px[2] += (4.0, 3.0)
    corners_only = RejectionRule(factor=100.0, margin_px=100.0)  # no whole-view rejection
    robust = calibrate_views(views, "pinhole", rule=corners_only)
    assert [(r.source, r.kind) for r in robust.rejected] == [("view03.png", "outlier")]
    assert "too few corners left" in robust.rejected[0].reason
    assert {d.source for d in robust.dropped} == {"view03.png"}
    assert "view03.png" not in [v.source for v in robust.views]
