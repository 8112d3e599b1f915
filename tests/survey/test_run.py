"""`vl survey-pad`'s core on rendered photos of a pad whose sheets were taped a few
millimetres off: it finds each sheet's displacement, names the one to fix, and writes a pad
file the rest of vl reads."""

import math

import numpy as np
import pytest
import yaml
from support.survey_photos import SURVEY_CAMERA, displaced_by_sheets, expected, render_photos

from vlcli.camera.file import save_camera
from vlcli.pad.file import load_pad_file
from vlcli.pad.resolve import resolve_pad
from vlcli.pipeline.locate import Locator
from vlcli.survey.run import survey_pad

PAD = resolve_pad("aruco-8")
SEED = 7


@pytest.fixture(scope="module")
def shoot(tmp_path_factory):
    """Six photos of aruco-8 with its sheets displaced by 1-5 mm (seeded), and a camera file."""
    folder = tmp_path_factory.mktemp("survey")
    built, moves = displaced_by_sheets(PAD, SEED)
    paths, _ = render_photos(built, folder)
    camera = folder / "camera.yaml"
    save_camera(SURVEY_CAMERA, camera)
    return folder, built, moves, [str(p) for p in paths], str(camera)


@pytest.mark.parametrize("reference", [None, 1])
def test_recovers_seeded_sheet_displacements_within_0_3_mm(shoot, tmp_path, reference):
    _, built, moves, photos, camera = shoot
    assert len(photos) == 6
    sizes = [np.linalg.norm(m.shift_m) * 1000 for m in moves.values()]
    assert min(sizes) >= 1.0 and max(sizes) <= 5.0 and len(moves) == 7
    result = survey_pad(photos, pad="aruco-8", camera=camera, output=tmp_path / "s.yaml",
                        reference_marker=reference)
    want = expected(PAD, built, reference)
    for m in result.markers:
        shift, turn = want[m.marker.id]
        error_mm = np.linalg.norm(m.displacement_m - shift) * 1000
        assert error_mm < 0.3, (m.marker.id, error_mm)
        assert abs(math.degrees(m.turn_rad - turn)) < 0.1
        assert m.offset_sigma_m < 0.3e-3  # and the sigma says it is this firm
    assert result.adjustment.rms_px < 0.5
    assert result.adjustment.gauge == ("centroid" if reference is None else "marker 1")


def test_the_verdict_names_the_sheet_furthest_off(shoot, tmp_path):
    _, built, _, photos, camera = shoot
    steps = []
    result = survey_pad(photos, pad="aruco-8", camera=camera, output=tmp_path / "s.yaml",
                        progress=lambda *step: steps.append(step))
    assert steps == [("detecting", j, 6) for j in range(1, 7)] + [("adjusting", 0, 1),
                                                                  ("adjusting", 1, 1)]
    want = expected(PAD, built)
    worst = max(PAD.markers, key=lambda m: np.linalg.norm(want[m.id][0]))
    assert not result.verdict.ok
    assert result.verdict.markers[0] == worst.id
    sheet = {m.marker.id: m for m in result.markers}[worst.id].sheets[0][0]
    assert result.verdict.sheets[0] == sheet.number
    offset = np.linalg.norm(want[worst.id][0]) * 1000
    assert result.verdict.text.startswith(f"{sheet.label} is {offset:.1f} mm") \
        or f"across {sheet.label}" in result.verdict.text
    assert "re-tape" in result.verdict.text and "fly with the surveyed file" in result.verdict.text


def test_the_surveyed_file_is_a_pad_file_the_locator_fits_better(shoot, tmp_path):
    *_, photos, camera = shoot
    out = tmp_path / "surveyed.yaml"
    result = survey_pad(photos, pad="aruco-8", camera=camera, output=out)
    surveyed = load_pad_file(out)
    assert [m.id for m in surveyed.markers] == [m.id for m in PAD.markers]
    assert surveyed.rings == PAD.rings and surveyed.bounds_m == PAD.bounds_m
    for m in result.markers:
        got = surveyed.marker(m.marker.id)
        assert np.allclose(np.asarray(got.center_m) - m.marker.center_m, m.displacement_m,
                           atol=1e-8)
        # what the gate is to allow for now: the printer's 0.3 mm and the survey's sigma
        assert got.tolerance_m == pytest.approx(math.hypot(0.3e-3, m.corner_sigma_m), abs=1e-6)
        assert 0 < m.corner_sigma_m < 0.3e-3
    assert surveyed.tolerance_m == max(m.tolerance_m for m in surveyed.markers)
    section = yaml.safe_load(out.read_text())["survey"]
    assert section["photos"] == photos and section["gauge"] == "centroid"
    assert section["verdict"] == result.verdict.text
    entry = section["markers"][2]
    assert entry["id"] == 1 and entry["sheets"] == [14] and entry["photos"] == 6
    assert np.allclose(entry["displacement_mm"], result.markers[2].displacement_m * 1000,
                       atol=1e-4)
    # vl locate with the surveyed file: every photo's corners fit one pose far more closely
    from vlcli.camera.file import load_camera

    cam = load_camera(camera)
    rms = {}
    for name, pad in (("nominal", PAD), ("surveyed", surveyed)):
        locator = Locator(pad, cam)
        rms[name] = [r.pose.reprojection_px if r.pose is not None else math.inf
                     for _, r in locator.run(photos)]
    # the validity gate refuses some photos of the pad as built with the nominal file
    assert all(np.isfinite(rms["surveyed"])) and not all(np.isfinite(rms["nominal"]))
    assert all(s < n / 2 for s, n in zip(rms["surveyed"], rms["nominal"])), rms


def test_the_pad_as_vl_sim_builds_it(tmp_path):
    """vlcli.synth.as_built's pad (sheets off by a random walk of taped joints, a print scale
    error): found within 0.3 mm. The print scale is beyond any photo (a bigger pad seen from
    further away looks the same), so the survey gives the pad at the file's scale."""
    from vlcli.synth.as_built import build

    built = build(PAD, seed=3, sheet_sigma_mm=1.5, curl_mm=0.0)  # printed 0.4 % large
    paths, _ = render_photos(built.pad, tmp_path, seed=30)
    camera = tmp_path / "camera.yaml"
    save_camera(SURVEY_CAMERA, camera)
    result = survey_pad([str(p) for p in paths], pad="aruco-8", camera=str(camera),
                        output=tmp_path / "s.yaml")
    want = expected(PAD, built.pad, scale=built.scale)
    assert abs(built.scale - 1) > 1e-4 and max(np.linalg.norm(v[0]) for v in want.values()) > 1e-3
    for m in result.markers:
        assert np.linalg.norm(m.displacement_m - want[m.marker.id][0]) < 0.3e-3


def test_a_pad_taped_true_is_as_its_file_says(tmp_path):
    paths, _ = render_photos(PAD, tmp_path, seed=20)
    camera = tmp_path / "camera.yaml"
    save_camera(SURVEY_CAMERA, camera)
    result = survey_pad([str(p) for p in paths], pad="aruco-8", camera=str(camera),
                        output=tmp_path / "s.yaml")
    assert result.verdict.ok and result.verdict.sheets == ()
    assert result.verdict.text.startswith("the pad is as its file says: every marker within 1 mm")
    assert max(m.offset_m for m in result.markers) < 0.2e-3


def test_fitted_sizes_stay_the_files_on_average(shoot, tmp_path):
    _, built, _, photos, camera = shoot
    out = tmp_path / "s.yaml"
    result = survey_pad(photos, pad="aruco-8", camera=camera, output=out, fit_scale=True)
    want = expected(PAD, built)
    scales = [m.scale for m in result.markers if m.marker.nested_in is None]
    assert abs(np.mean(scales)) < 1e-12 and max(abs(s) for s in scales) < 2e-3
    for m in result.markers:  # the sizes were printed right: still found within 0.3 mm
        assert np.linalg.norm(m.displacement_m - want[m.marker.id][0]) < 0.3e-3
        assert load_pad_file(out).marker(m.marker.id).size_m == pytest.approx(
            m.marker.size_m * (1 + m.scale), abs=1e-9)
    entry = yaml.safe_load(out.read_text())["survey"]["markers"][0]
    assert "scale_change_ppm" in entry and entry["scale_sigma_ppm"] > 0
