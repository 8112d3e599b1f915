"""make_pad's core: what it writes beside the PDF, the PNG, and all-or-nothing writing."""

import dataclasses
import io
import os

import numpy as np
import pytest
from PIL import Image

from vlcli.pad import make as core
from vlcli.pad.board import load_board_file, make_board
from vlcli.errors import InputError, VlError
from vlcli.pad.drawing import pad_shapes, rasterize
from vlcli.pad.file import load_pad_file
from vlcli.pad.resolve import resolve_pad

SMALL_PAD = """\
vl_pad: 1
name: small
dictionary: 4x4_50
markers:
  - {id: 3, size_mm: 60, center_mm: [-40, 0]}
  - {id: 7, size_mm: 40, center_mm: [50, 10], rotation_deg: 30}
"""


def test_pad_pdf_and_the_yaml_beside_it(tmp_path):
    made = core.make_pad(tmp_path / "pad.pdf", pad="aruco-8")
    assert (tmp_path / "pad.pdf").read_bytes().startswith(b"%PDF")
    assert made.yaml_path == tmp_path / "pad.yaml" and made.yaml_written
    assert sorted(os.listdir(tmp_path)) == ["pad.pdf", "pad.yaml"]
    printed, shipped = load_pad_file(made.yaml_path), resolve_pad("aruco-8")
    as_printed = tuple(dataclasses.replace(m, tolerance_m=None) for m in printed.markers)
    assert as_printed == shipped.markers and printed.rings == shipped.rings
    assert all(m.tolerance_m is not None for m in printed.markers)  # how it was tiled
    assert printed.bounds_m == pytest.approx(shipped.bounds_m)
    summary = made.to_dict()
    counts = summary["columns"], summary["rows"], summary["sheets"], summary["pages"]
    assert counts == (9, 6, 54, 55)
    assert summary["page"] == "A4 portrait" and summary["png"] is None
    assert [m["id"] for m in summary["pad"]["markers"]] == [246, 164, 1, 2, 3, 4, 6, 7]


def test_board_pdf_and_its_board_file(tmp_path):
    made = core.make_pad(tmp_path / "board.pdf", board="charuco", squares="7x5", square_size="30mm",
                         marker_size="22mm", dictionary="6x6_250")
    assert made.yaml_path == tmp_path / "board.yaml"
    expected = make_board("charuco", "7x5", "30mm", "22mm", "6x6_250")
    assert load_board_file(made.yaml_path) == expected
    summary = made.to_dict()["board"]
    assert summary["squares"] == [7, 5] and summary["inner_corners"] == [6, 4]
    made = core.make_pad(tmp_path / "chess.pdf", board="chessboard", squares="10x7",
                         square_size="25mm")
    assert made.to_dict()["board"]["inner_corners"] == [9, 6]
    assert "10x7 squares (9x6 inner corners)" in made.artwork.info_line


def test_default_output_is_named_after_the_pad(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    made = core.make_pad(pad="aruco-single", page="a3")
    assert made.pdf_path.name == "aruco-single.pdf" and (tmp_path / "aruco-single.yaml").is_file()


def test_the_input_pad_file_is_not_rewritten(tmp_path):
    source = tmp_path / "small.yaml"
    source.write_text(SMALL_PAD)
    made = core.make_pad(tmp_path / "small.pdf", pad=str(source))
    assert not made.yaml_written and source.read_text() == SMALL_PAD
    assert (tmp_path / "small.pdf").is_file()


def test_png_is_the_exact_raster_with_its_dpi(tmp_path):
    source = tmp_path / "small.yaml"
    source.write_text(SMALL_PAD)
    calls = []
    made = core.make_pad(tmp_path / "out.pdf", pad=str(source), dpi=72,
                         progress=lambda done, total, width: calls.append((done, total, width)))
    pad = load_pad_file(source)
    image = Image.open(made.png_path)
    assert image.mode == "L" and image.info["dpi"] == pytest.approx((72, 72), abs=0.01)
    expected = rasterize(pad, px_per_m=72 / 0.0254)
    assert made.png_size_px == (expected.shape[1], expected.shape[0]) == image.size
    assert (np.asarray(image) == expected).all()
    assert calls[-1][:2] == (expected.shape[0], expected.shape[0])


def test_png_bands_join_without_a_seam():
    pad = resolve_pad("aruco-single")
    shapes = pad_shapes(pad)
    out = io.BytesIO()
    width, height = core.write_png(out, shapes, pad.bounds_m, 40, band_px=3000)
    image = np.asarray(Image.open(io.BytesIO(out.getvalue())))
    assert height > 3000 // width + 1  # many bands
    assert (image == rasterize(None, 40 / 0.0254, bounds_m=pad.bounds_m, shapes=shapes)).all()


def test_nothing_is_left_when_a_late_step_fails(tmp_path, monkeypatch):
    (tmp_path / "pad.pdf").write_bytes(b"old pdf")

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(core, "write_png", broken)
    with pytest.raises(VlError, match="No space left"):
        core.make_pad(tmp_path / "pad.pdf", pad="aruco-single", png=True)
    assert sorted(os.listdir(tmp_path)) == ["pad.pdf"]
    assert (tmp_path / "pad.pdf").read_bytes() == b"old pdf"


def test_nothing_is_left_when_interrupted(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(core, "write_png", interrupted)
    with pytest.raises(KeyboardInterrupt):
        core.make_pad(tmp_path / "pad.pdf", pad="aruco-single", png=True)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kwargs, words", [
    ({}, "say what to print"),
    ({"pad": "aruco-8", "board": "charuco"}, "not both"),
    ({"pad": "aruco-8", "squares": "7x5"}, "--squares"),
    ({"board": "chessboard"}, "--squares"),
    ({"board": "chessboard", "squares": "7x5"}, "--square-size"),
    ({"pad": "aruco-8", "dpi": 5}, "--dpi"),
    ({"pad": "aruco-8", "dpi": 2400}, "megapixels"),
    ({"pad": "aruco-8", "overlap_mm": 2}, "--overlap-mm"),
])
def test_bad_requests_are_input_errors(tmp_path, kwargs, words):
    with pytest.raises(InputError, match=words):
        core.make_pad(tmp_path / "x.pdf", **kwargs)
    assert os.listdir(tmp_path) == []


def test_the_pad_file_states_how_closely_the_tiling_can_be_assembled(tmp_path):
    """One sheet: the print's accuracy for every marker. Taped sheets: more the more joints
    lie between a marker and the central sheet, the largest for the whole pad. A tolerance the
    pad file states already is kept."""
    from vlcli.pad import tolerance

    (tmp_path / "small.yaml").write_text(SMALL_PAD)
    one = load_pad_file(core.make_pad(tmp_path / "one.pdf", pad=str(tmp_path / "small.yaml"))
                        .yaml_path)
    assert [m.tolerance_m * 1000 for m in one.markers] == [tolerance.PRINT_TOLERANCE_MM] * 2
    assert one.tolerance_m * 1000 == tolerance.PRINT_TOLERANCE_MM
    made = core.make_pad(tmp_path / "a4.pdf", pad="aruco-8")
    tiled = load_pad_file(made.yaml_path)
    by_id = {m.id: m.tolerance_m * 1000 for m in tiled.markers}
    # 9 x 6 sheets: the centre pair straddles the middle joint; every marker is some whole
    # number of joints from the central sheet, the outer ones at least as many as the centre
    assert by_id[246] == by_id[164] == pytest.approx(tolerance.joint_tolerance_mm(1), abs=1e-3)
    joint2 = tolerance.JOINT_TOLERANCE_MM**2
    joints = {i: round((t**2 - tolerance.PRINT_TOLERANCE_MM**2) / joint2)
              for i, t in by_id.items()}
    for i, t in by_id.items():
        assert t == pytest.approx(tolerance.joint_tolerance_mm(joints[i]), abs=1e-3)
        assert joints[i] >= joints[246]
    assert max(joints.values()) >= 3
    assert tiled.tolerance_m * 1000 == pytest.approx(max(by_id.values()))
    assert made.to_dict()["pad"]["tolerance_mm"] == pytest.approx(max(by_id.values()))
    (tmp_path / "stated.yaml").write_text("tolerance_mm: 2.5\n" + SMALL_PAD)
    kept = load_pad_file(core.make_pad(tmp_path / "kept.pdf", pad=str(tmp_path / "stated.yaml"))
                         .yaml_path)
    assert kept.tolerance_m == pytest.approx(0.0025) and kept.marker(3).tolerance_m is None
