"""--report: the three pictures, showing what they claim to."""

import numpy as np

from vlcli.calibration.report import (
    COVERAGE,
    DENSITY,
    UNDISTORTED,
    UNCERTAINTY,
    VIEW_ERRORS,
    undistort,
    write_report,
)
from vlcli.calibration.run import calibrate_detected, detect_frames
from support.calibration_views import (
    ViewSpec,
    render_set,
    render_view,
    scenario,
    wobble,
)


def outcome_with_an_outlier():
    sc = scenario("charuco-seed002")
    renders = render_set(sc.board, sc.camera, sc.specs)
    frames = [(f"v{i}.png", image, None) for i, (image, _) in enumerate(renders)]
    frames[2] = ("bent.png", wobble(renders[2][0], 4.0), None)
    return sc, calibrate_detected(detect_frames(frames, sc.board), sc.board, "pinhole")


def test_the_report_draws_used_corners_rejected_views_and_errors(tmp_path):
    import cv2

    _sc, outcome = outcome_with_an_outlier()
    assert [r.source for r in outcome.calibration.rejected] == ["bent.png"]
    written = write_report(tmp_path / "report", outcome)
    assert sorted(p.name for p in written) == sorted([COVERAGE, UNDISTORTED, VIEW_ERRORS,
                                                      UNCERTAINTY, DENSITY])

    coverage = cv2.imread(str(tmp_path / "report" / COVERAGE))
    assert coverage.shape == (450, 800, 3)
    # every used corner is drawn in colour (not grey) where it was seen
    for view in outcome.calibration.views[:5]:
        for x, y in view.corners_px[:3]:
            b, g, r = coverage[int(round(y)), int(round(x))].astype(int)
            assert max(b, g, r) - min(b, g, r) > 60
    bent = next(v for v in outcome.detected.views if v.source == "bent.png")
    x, y = np.rint(bent.corners_px[0]).astype(int)
    assert tuple(coverage[y, x]) == (0, 0, 255)  # a red cross

    errors = cv2.imread(str(tmp_path / "report" / VIEW_ERRORS))
    red = np.all(errors == (40, 40, 220), axis=2)
    blue = np.all(errors == (200, 120, 40), axis=2)
    assert red.any() and blue.any()
    # the rejected view's bar is far taller than any used view's
    assert np.flatnonzero(red.any(axis=1)).min() < np.flatnonzero(blue.any(axis=1)).min() - 100

    both = cv2.imread(str(tmp_path / "report" / UNDISTORTED), cv2.IMREAD_GRAYSCALE)
    assert both.shape == (450, 1600)

    # the uncertainty map: viridis, dark where the model is sure, bright where it is not
    heat = cv2.imread(str(tmp_path / "report" / UNCERTAINTY)).astype(int)
    assert heat.shape == (450, 800, 3)
    unc = outcome.uncertainty[0]
    near = {name: unc.map_px[iy, ix] for name, (iy, ix) in
            {"centre": (len(unc.ys) // 2, len(unc.xs) // 2), "corner": (-1, -1)}.items()}
    assert near["corner"] > 3 * near["centre"]
    centre = heat[220:230, 395:405, 1]  # viridis' green rises with the value
    corner = heat[436:440, 786:790, 1]
    assert np.median(corner) > np.median(centre) + 40


def test_undistorting_puts_corners_where_a_pinhole_camera_would():
    import cv2

    sc = scenario("chessboard-wide")
    spec = ViewSpec(0.3, 0.3, 0.35, 15, -10)
    image, truth = render_view(sc.board, sc.camera, spec, oversample=2)
    flat = undistort(image, sc.camera)
    found, corners = cv2.findChessboardCorners(flat, sc.board.inner_corners)
    assert found
    ideal = cv2.undistortPoints(truth.reshape(-1, 1, 2), sc.camera.K, sc.camera.D,
                                P=sc.camera.K).reshape(-1, 2)
    corners = corners.reshape(-1, 2)
    if np.abs(corners[::-1] - ideal).mean() < np.abs(corners - ideal).mean():
        corners = corners[::-1]
    assert np.abs(corners - ideal).max() < 1.0


def test_the_density_map_marks_empty_cells_and_a_missing_edge(tmp_path):
    import cv2
    from dataclasses import replace

    _sc, outcome = outcome_with_an_outlier()
    quality = outcome.quality
    density = quality.density.copy()
    density[:, 0] = 0  # pretend nothing reached the first column
    outcome = replace(outcome, quality=replace(quality, density=density,
                                               edges_missing=("left",)))
    write_report(tmp_path, outcome)
    image = cv2.imread(str(tmp_path / DENSITY))
    assert image.shape == (450, 800, 3)
    assert tuple(image[225, 1]) == (0, 0, 255)  # the left band's red frame
    assert tuple(image[200, 25]) == (40, 40, 160)  # an empty cell
    filled = np.unravel_index(np.argmax(density), density.shape)
    y = int((filled[0] + 0.5) * 450 / density.shape[0])
    x = int(filled[1] * 800 / density.shape[1]) + 40
    assert image[y, x].min() > 200  # the fullest cell is the brightest
