"""The verdict and advice follow from how the views were taken."""

import numpy as np
import pytest

from vlcli.calibration.quality import GOOD, assess, board_tilt_deg
from vlcli.calibration.robust import calibrate_views
from support.calibration_views import ViewSpec, board_pose, scenario, standard_specs
from vlcli.calibration.views import BoardView
from vlcli.synth.render import project
from vlcli.synth.target import board_points_to_target

SC = scenario("charuco-seed002")


def views_for(specs, jitter_px=0.05):
    """Exact corner projections plus jitter: a detector's output without rendering."""
    rng = np.random.default_rng(0)
    points = SC.board.corners_board_m()
    out = []
    for i, spec in enumerate(specs):
        px = project(board_points_to_target(SC.board, points), SC.camera,
                     board_pose(SC.camera, spec))
        inside = ((px[:, 0] >= 0) & (px[:, 0] < SC.camera.width_px) & (px[:, 1] >= 0)
                  & (px[:, 1] < SC.camera.height_px))
        ids = np.flatnonzero(inside)
        out.append(BoardView(f"v{i}", SC.camera.size, ids,
                             px[ids] + rng.normal(0, jitter_px, (len(ids), 2)), points[ids]))
    return out


def test_a_careful_set_of_views_is_good_with_nothing_to_advise():
    quality = assess(calibrate_views(views_for(standard_specs(16, 0.3)), "pinhole"))
    assert quality.verdict == GOOD
    assert quality.advice == ()
    assert set(quality.corner_cells_seen) == {"top-left", "top-right", "bottom-left",
                                              "bottom-right"}
    assert sum(t > 20 for t in quality.tilts_deg) >= 8


def test_flat_views_in_the_middle_get_told_to_tilt_and_reach_the_corners():
    rng = np.random.default_rng(1)
    specs = [ViewSpec(0.5 + rng.uniform(-0.05, 0.05), 0.5 + rng.uniform(-0.05, 0.05),
                      0.45 * rng.uniform(0.9, 1.1), rng.uniform(-5, 5), rng.uniform(-5, 5),
                      rng.uniform(-40, 40)) for _ in range(6)]
    quality = assess(calibrate_views(views_for(specs), "pinhole"))
    assert quality.verdict != GOOD
    text = " | ".join(quality.advice)
    assert "tilt the board more" in text
    assert "few views near the image corners" in text
    assert "only 6 views" in text
    assert max(quality.tilts_deg) < 10


@pytest.mark.parametrize("tilt", [0.0, 30.0, 60.0])
def test_board_tilt_is_the_angle_between_board_and_image(tilt):
    import cv2

    pose = board_pose(SC.camera, ViewSpec(0.5, 0.5, 0.3, tilt, 0.0, 25.0))
    rvec, _ = cv2.Rodrigues(pose.R_pad_cam.T)
    assert board_tilt_deg(rvec.ravel()) == pytest.approx(tilt, abs=1e-6)


# --- issue 20: rich models that run wild, and the projection uncertainty ---------------------


def test_a_rational_model_the_views_do_not_determine_is_poor_never_usable():
    """Seed 002's mild lens in 13 views: the pinhole model is fine; the rational one fits as
    well by RMS but its terms trade off (k2 = 12.9 +- 18): not determined, so poor."""
    from support.uncertainty_truth import grid_set
    from vlcli.calibration.uncertainty import of_calibration, summaries

    views = grid_set(SC.camera, 13, 0.3, 0, distance_m=0.45).views()
    verdicts = {}
    for model in ("pinhole", "rational"):
        cal = calibrate_views(views, model)
        verdicts[model] = assess(cal, summaries(of_calibration(cal)))
    lean, rich = verdicts["pinhole"], verdicts["rational"]
    assert lean.undetermined == () and lean.verdict != "poor"
    assert "k2" in rich.undetermined and rich.verdict == "poor"
    assert any("not determined by these views: " in a and "k2 = " in a for a in rich.advice)


def test_the_uncertainty_decides_the_verdict_when_the_rms_cannot():
    from dataclasses import replace

    from vlcli.calibration.uncertainty import of_calibration, summaries

    cal = calibrate_views(views_for(standard_specs(16, 0.3)), "pinhole")
    at = summaries(of_calibration(cal))
    assert assess(cal, at).verdict == GOOD
    shaky = [replace(u, p95_px=3.0, corners_px=(4.0, 0.1, 0.1, 0.1)) for u in at]
    quality = assess(cal, shaky)
    assert quality.verdict == "poor"
    assert any("top-left 4 px" in a for a in quality.advice)
    assert any("3 px over 5 % of the image" in a for a in quality.advice)


def test_an_edge_no_corner_reached_is_named_and_the_density_map_counts_every_corner():
    specs = [ViewSpec(u, v, 0.3, 25 * (-1) ** k, 15, 10 * k)
             for k, (u, v) in enumerate([(0.6, 0.3), (0.75, 0.5), (0.6, 0.7), (0.8, 0.25),
                                         (0.8, 0.75), (0.65, 0.5)] * 2)]
    views = views_for(specs)
    quality = assess(calibrate_views(views, "pinhole"))
    assert quality.edges_missing == ("left",)
    assert "no corner within 15% of the left edge: add views with the board there" in \
        quality.advice
    assert quality.density.sum() == sum(v.count for v in views)
    assert quality.density.shape == (12, 16)
    assert quality.density[:, :2].sum() == 0 and quality.density[:, -3:].sum() > 0


def test_vl_calibrate_holds_a_wild_rational_models_denominator_at_0_and_solves_again():
    """The same 13 views through vl calibrate's own path: k4-k6 held at 0, the rest solved
    again, so the model no longer runs wild (0.8 px in the worst corner, not 730) and k1, k2
    come out as the lens's."""
    from support.uncertainty_truth import grid_set
    from vlcli.calibration.run import Detected, calibrate_detected

    views = grid_set(SC.camera, 13, 0.3, 0, distance_m=0.45).views()
    outcome = calibrate_detected(Detected(views=views, frames_read=13), SC.board, "rational")
    solution = outcome.calibration.solution
    assert solution.fixed == ("k4", "k5", "k6")
    assert solution.camera.distortion[5:] == (0.0, 0.0, 0.0)
    assert solution.std["k5"] == 0.0
    assert outcome.quality.undetermined == () and outcome.quality.verdict != "poor"
    assert outcome.quality.advice[0].startswith("not determined by these views: k1 = 1.2 ± 15")
    assert "k4, k5, k6 held at 0 and the rest solved again" in outcome.quality.advice[0]
    assert max(u.worst_corner_px for u in outcome.uncertainty) < 2.0
    k1, k2 = solution.camera.distortion[:2]
    assert k1 == pytest.approx(0.0486, abs=0.01) and k2 == pytest.approx(-0.0907, abs=0.03)
    assert outcome.camera.metadata["distortion_held_at_0"] == "k4 k5 k6"
