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
