"""Marker dictionaries by OpenCV name or from OpenCV's dictionary YAML, in pads and boards."""

import numpy as np
import pytest
from typer.testing import CliRunner

from tests.support.media import write_dictionary
from vlcli.errors import InputError
from vlcli.pad import dictionaries


def test_opencvs_dictionary_file_reads_to_the_same_dictionary(tmp_path):
    d = write_dictionary(tmp_path / "markers.yml", name=None)
    key = dictionaries.canonical_name("markers.yml", tmp_path)
    assert key == str(tmp_path / "markers.yml")
    assert (dictionaries.size(key), dictionaries.bits_per_side(key)) == (12, 5)
    got = dictionaries.get(key)
    assert np.array_equal(got.bytesList, d.bytesList) and got.markerSize == 5
    assert got.maxCorrectionBits == d.maxCorrectionBits
    expected = d.generateImageMarker(4, 7, borderBits=1)
    assert np.array_equal(dictionaries.marker_cells(key, 4), expected)
    assert dictionaries.label(key) == "markers.yml"


def test_the_older_yaml_header_a_named_node_and_unquoted_bits(tmp_path):
    (tmp_path / "old.yml").write_text("%YAML:1.0\nnmarkers: 2\nmarkersize: 3\n"
                                      'marker_0: "100110101"\nmarker_1: 011001011\n')
    key = dictionaries.canonical_name(str(tmp_path / "old.yml"))
    bits = dictionaries.marker_cells(key, 1)[1:-1, 1:-1] // 255
    assert bits.ravel().tolist() == [0, 1, 1, 0, 0, 1, 0, 1, 1]
    write_dictionary(tmp_path / "named.yml", markers=3, bits=4, name="my_board_dict")
    assert dictionaries.size(dictionaries.canonical_name(str(tmp_path / "named.yml"))) == 3


@pytest.mark.parametrize("text, message", [
    ("nmarkers: 2\nmarkersize: 3\nmarker_0: '100110101'\n", "marker_1: missing (nmarkers is 2)"),
    ("nmarkers: 1\nmarkersize: 3\nmarker_0: '1001'\n", "marker_0: has 4 bits; a 3x3 marker has 9"),
    ("nmarkers: 1\nmarkersize: 3\nmarker_0: '10011010x'\n", "is not a string of 0s and 1s"),
    ("nmarkers: two\nmarkersize: 3\n", "nmarkers: 'two' is not a whole number"),
    ("nmarkers: 1\nmarkersize: 3\ndictEncoding: 1\nmarker_0: [100, 0]\n",
     "cell-ratio dictionaries are not supported"),
    ("markers: []\n", "not an OpenCV dictionary file"),
])
def test_bad_dictionary_files_are_named_with_the_field(tmp_path, text, message):
    path = tmp_path / "d.yml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        dictionaries.canonical_name(str(path))
    assert str(info.value).startswith(str(path)) and message in str(info.value)


def test_a_missing_dictionary_file_says_where_it_looked(tmp_path):
    with pytest.raises(InputError, match=f"no such dictionary file 'gone.yml' \\(looked for "
                                         f"{tmp_path}/gone.yml\\)"):
        dictionaries.canonical_name("gone.yml", tmp_path)


def test_a_pad_with_a_dictionary_file_beside_it_is_located(tmp_path, monkeypatch):
    from vlcli.camera.file import load_camera, save_camera
    from vlcli.cli import app
    from vlcli.geometry import look_down_pose
    from vlcli.pad.file import load_pad_file
    from vlcli.synth.render import render
    from vlcli.synth.target import PlanarTarget

    import cv2

    pads = tmp_path / "pads"
    pads.mkdir()
    write_dictionary(pads / "club.yml", markers=12, bits=5)
    (pads / "club-pad.yaml").write_text(
        "vl_pad: 1\nname: club\ndictionary: club.yml\nmarkers:\n"
        "  - {id: 3, size_mm: 200, center_mm: [-150, 0]}\n"
        "  - {id: 9, size_mm: 200, center_mm: [150, 0]}\n")
    monkeypatch.chdir(tmp_path)  # elsewhere than the pad file: club.yml is found beside it
    pad = load_pad_file("pads/club-pad.yaml")
    assert {m.dictionary for m in pad.markers} == {str(pads / "club.yml")}
    camera = load_camera("seed-002").scaled(640, 360)
    save_camera(camera, tmp_path / "camera.yaml")
    image = render(PlanarTarget.from_pad(pad), camera, look_down_pose(0.05, 0.02, 1.5, 10, 5, 0),
                   oversample=3)
    cv2.imwrite(str(tmp_path / "view.png"), image)
    result = CliRunner().invoke(app, ["locate", "view.png", "--pad", "pads/club-pad.yaml",
                                      "--camera", "camera.yaml", "--json"])
    assert result.exit_code == 0, result.output
    import json

    found = json.loads(result.stdout)
    assert sorted(found["marker_ids"]) == [3, 9]
    assert found["position_m"] == pytest.approx([0.05, 0.02, 1.5], abs=0.01)


def test_a_pad_file_names_a_bad_dictionary_file_and_an_id_outside_it(tmp_path):
    from vlcli.pad.file import load_pad_file

    write_dictionary(tmp_path / "small.yml", markers=4, bits=4)
    (tmp_path / "pad.yaml").write_text(
        "vl_pad: 1\ndictionary: small.yml\nmarkers:\n  - {id: 7, size_mm: 100, center_mm: [0, 0]}\n")
    with pytest.raises(InputError, match="markers\\[0\\].id: 7 is outside small.yml \\(ids 0-3\\)"):
        load_pad_file(tmp_path / "pad.yaml")
    (tmp_path / "pad.yaml").write_text(
        "vl_pad: 1\ndictionary: nowhere.yml\nmarkers:\n  - {id: 1, size_mm: 100, center_mm: [0, 0]}\n")
    with pytest.raises(InputError, match="dictionary: no such dictionary file 'nowhere.yml'"):
        load_pad_file(tmp_path / "pad.yaml")


def test_a_charuco_board_from_a_dictionary_file(tmp_path, monkeypatch):
    from vlcli.pad.board import load_board_file, make_board

    write_dictionary(tmp_path / "board.yml", markers=20, bits=5)
    monkeypatch.chdir(tmp_path)
    board = make_board("charuco", "7x5", "30mm", "22mm", "board.yml")
    assert board.dictionary == str(tmp_path / "board.yml")
    assert "board.yml" in board.describe()
    assert board.to_cv2().getDictionary().markerSize == 5
    with pytest.raises(InputError, match="--dict: .*has 20 ids; a 9x7 board needs 31"):
        make_board("charuco", "9x7", "30mm", "22mm", "board.yml")
    sub = tmp_path / "boards"
    sub.mkdir()
    (sub / "b.yaml").write_text("vl_board: 1\nboard: charuco\nsquares: [7, 5]\n"
                                "square_size_mm: 30\nmarker_size_mm: 22\ndictionary: ../board.yml\n")
    assert load_board_file(sub / "b.yaml").dictionary == str(tmp_path / "board.yml")
