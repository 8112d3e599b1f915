"""`vl survey-pad` from the command line: the table and verdict, --json, and one error line
(exit status 2, nothing written) for each kind of bad input."""

import json
import os
import shutil

import cv2
import numpy as np
import pytest
from support.survey_photos import SURVEY_CAMERA, displaced_by_sheets, render_photos
from typer.testing import CliRunner

from vlcli.camera.file import save_camera
from vlcli.cli import app
from vlcli.pad.file import dump_pad, load_pad_file
from vlcli.pad.resolve import resolve_pad


def run(args, cwd):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(app, ["survey-pad", *args])
    finally:
        os.chdir(old)


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    folder = tmp_path_factory.mktemp("photos")
    built, _ = displaced_by_sheets(resolve_pad("aruco-8"), seed=7)
    paths, truths = render_photos(built, folder)
    save_camera(SURVEY_CAMERA, folder / "camera.yaml")
    return folder, paths, truths


@pytest.fixture
def work(tmp_path, shots):
    """The photos and camera file copied into a fresh folder, the test's working directory."""
    folder, paths, truths = shots
    for p in paths:
        shutil.copy(p, tmp_path / p.name)
    shutil.copy(folder / "camera.yaml", tmp_path / "camera.yaml")
    return tmp_path, [p.name for p in paths], truths


def one_error_line(result):
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.output
    return result.stderr


def test_table_verdict_and_file(work):
    folder, photos, _ = work
    result = run([*photos, "--camera", "camera.yaml", "-o", "built.yaml"], folder)
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "vl survey-pad: pad aruco-8, 6 photos" in out and "dx mm" in out
    assert "re-tape" in out and "or fly with the surveyed file" in out
    assert "wrote built.yaml: the pad as built; use it with --pad built.yaml" in out
    assert load_pad_file(folder / "built.yaml").name == "aruco-8"


def test_json(work):
    folder, photos, _ = work
    result = run(["photo*.png", "--camera", "camera.yaml", "--json", "--reference-marker", "246",
                  "--tolerance-mm", "0.5"], folder)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["output"] == "aruco-8-surveyed.yaml" and (folder / data["output"]).is_file()
    assert data["ok"] is False and data["sheets_to_fix"] and data["gauge"] == "marker 246"
    assert data["tolerance_mm"] == 0.5 and data["layout"].startswith("9 x 6 sheets of A4")
    assert [p["image"] for p in data["photos"]] == sorted(photos)
    assert all(p["rms_px"] < 0.5 and len(p["marker_ids"]) == 8 for p in data["photos"])
    m246 = next(m for m in data["markers"] if m["id"] == 246)
    assert m246["displacement_mm"] == [0.0, 0.0] and m246["sheets"] == [23, 32]
    off = [m for m in data["markers"] if m["offset_mm"] > 0.5]
    assert {m["id"] for m in off} == set(data["markers_off"])
    assert data["verdict"] and result.stderr == ""


def test_a_camera_file_without_an_image_size_takes_the_first_photos(work):
    folder, photos, _ = work
    text = (folder / "camera.yaml").read_text().splitlines()
    (folder / "nosize.yaml").write_text("\n".join(
        line for line in text if not line.startswith(("image_width", "image_height"))))
    result = run([*photos, "--camera", "nosize.yaml", "-o", "s.yaml"], folder)
    assert result.exit_code == 0, result.output
    assert "note: the camera file nosize.yaml gives no image size: taking 1600x1200 px from " \
           "photo0.png" in result.stderr


def test_too_few_photos(work):
    folder, photos, _ = work
    line = one_error_line(run([*photos[:2], "--camera", "camera.yaml"], folder))
    assert "2 photo(s) given: a survey needs at least 3" in line
    assert not (folder / "aruco-8-surveyed.yaml").exists()


def test_a_marker_seen_in_fewer_than_two_photos(work):
    folder, photos, truths = work
    for name, truth in list(zip(photos, truths))[1:]:  # marker 4 left in photo0 only
        image = cv2.imread(str(folder / name))
        corners = truth.marker(4).corners_px
        centre = corners.mean(axis=0)
        grown = centre + 1.3 * (corners - centre)
        cv2.fillPoly(image, [np.round(grown).astype(np.int32)], (255, 255, 255))
        cv2.imwrite(str(folder / name), image)
    line = one_error_line(run([*photos, "--camera", "camera.yaml"], folder))
    assert "every marker must be seen whole in at least 2 photos, but marker 4 in 1 " \
           "(photo0.png)" in line
    assert not (folder / "aruco-8-surveyed.yaml").exists()


def test_a_photo_of_the_wrong_size(work):
    folder, photos, _ = work
    image = cv2.imread(str(folder / photos[3]))
    cv2.imwrite(str(folder / photos[3]), cv2.resize(image, (800, 600)))
    line = one_error_line(run([*photos, "--camera", "camera.yaml"], folder))
    assert f"{photos[3]}: the photo is 800x600 px but the camera file camera.yaml is for " \
           "1600x1200 px" in line


def test_unreadable_photo_and_missing_files(work):
    folder, photos, _ = work
    (folder / "notes.png").write_text("not a picture")
    assert "notes.png" in one_error_line(run([*photos, "notes.png", "--camera", "camera.yaml"],
                                             folder))
    assert "nope.yaml" in one_error_line(run([*photos, "--camera", "nope.yaml"], folder))
    assert "missing.png" in one_error_line(run([*photos, "missing.png", "--camera",
                                                "camera.yaml"], folder))


def test_the_pad_file_itself_is_never_overwritten(work):
    folder, photos, _ = work
    (folder / "pad.yaml").write_text(dump_pad(resolve_pad("aruco-8")))
    before = (folder / "pad.yaml").read_text()
    line = one_error_line(run([*photos, "--camera", "camera.yaml", "--pad", "pad.yaml", "-o",
                               "pad.yaml"], folder))
    assert "is the pad file being surveyed" in line
    assert (folder / "pad.yaml").read_text() == before


@pytest.mark.parametrize("args, words", [
    (["--tolerance-mm", "nan"], "--tolerance-mm"),
    (["--tolerance-mm", "-1"], "--tolerance-mm"),
    (["--reference-marker", "99"], "99 is not a marker of pad 'aruco-8'"),
    (["-o", "out.txt"], "must be a .yaml file"),
    (["--page", "b7"], "--page"),
])
def test_bad_options(work, args, words):
    folder, photos, _ = work
    line = one_error_line(run([*photos, "--camera", "camera.yaml", *args], folder))
    assert words in line
    assert not (folder / "aruco-8-surveyed.yaml").exists()


def test_photos_of_another_pad(work):
    folder, photos, _ = work
    line = one_error_line(run([*photos, "--camera", "camera.yaml", "--pad", "aruco-single"],
                              folder))
    assert "found in 0 of 6 photo(s)" in line
