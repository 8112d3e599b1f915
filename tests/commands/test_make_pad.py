"""`vl make-pad` from the command line: what it says, and one error line for bad input."""

import json
import os

import pytest
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.pad.file import load_pad_file


def run(args, cwd):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(app, ["make-pad", *args])
    finally:
        os.chdir(old)


def test_newcomer_prints_aruco_8(tmp_path):
    result = run(["aruco-8", "-o", "pad.pdf"], tmp_path)
    assert result.exit_code == 0, result.output
    assert "wrote pad.pdf: aruco-8 on 9 x 6 sheets of A4 portrait" in result.stdout
    assert "55 pages" in result.stdout and "wrote pad.yaml" in result.stdout
    assert "#246 120" in result.stdout
    assert load_pad_file(tmp_path / "pad.yaml").name == "aruco-8"
    assert result.stderr == ""


def test_board_output_counts_squares_and_inner_corners(tmp_path):
    result = run(["--board", "chessboard", "--squares", "10x7", "--square-size", "25mm",
                  "-o", "chess.pdf"], tmp_path)
    assert result.exit_code == 0, result.output
    assert "10x7 squares (9x6 inner corners)" in result.stdout
    assert "1 sheet of A4 landscape" in result.stdout and "wrote chess.yaml" in result.stdout


def test_json_summary(tmp_path):
    result = run(["--board", "charuco", "--squares", "7x5", "--square-size", "30mm",
                  "--marker-size", "22mm", "--dict", "6x6_250", "-o", "board.pdf", "--json"],
                 tmp_path)
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["board"]["squares"] == [7, 5] and summary["board"]["inner_corners"] == [6, 4]
    assert summary["pdf"] == "board.pdf" and summary["yaml"] == "board.yaml"
    assert summary["sheets"] == 1 and (tmp_path / "board.pdf").is_file()


def test_png_with_dpi(tmp_path):
    result = run(["aruco-single", "--page", "fit", "-o", "one.pdf", "--dpi", "60"], tmp_path)
    assert result.exit_code == 0, result.output
    assert "wrote one.png: 638 x 638 px at 60 dpi" in result.stdout
    assert "1 page of 270 x 286 mm (fit)" in result.stdout
    assert sorted(os.listdir(tmp_path)) == ["one.pdf", "one.png", "one.yaml"]


PAD_HEAD = "vl_pad: 1\nname: bad\ndictionary: 6x6_250\nmarkers:\n"
BAD_FILES = {
    "invalid YAML": ("markers: [unclosed\n", "invalid YAML"),
    "id outside dictionary": (PAD_HEAD + "  - {id: 250, size_mm: 100, center_mm: [0, 0]}\n",
                              "250 is outside DICT_6X6_250"),
    "overlapping markers": (PAD_HEAD + "  - {id: 1, size_mm: 100, center_mm: [0, 0]}\n"
                                       "  - {id: 2, size_mm: 100, center_mm: [60, 0]}\n",
                            "overlaps"),
    "too small to print": (PAD_HEAD + "  - {id: 1, size_mm: 5, center_mm: [0, 0]}\n",
                           "too small to print"),
    "NaN centre": (PAD_HEAD + "  - {id: 1, size_mm: 100, center_mm: [.nan, 0]}\n",
                   "markers[0].center_mm: [nan, 0]: x nan is not a finite number"),
    "infinite extent": (PAD_HEAD + "  - {id: 1, size_mm: 100, center_mm: [0, 0]}\n"
                                   "extent_mm: [.inf, 300]\n",
                        "extent_mm: [inf, 300]: x inf is not a finite number"),
    "NaN ring": (PAD_HEAD + "  - {id: 1, size_mm: 100, center_mm: [0, 0]}\n"
                            "rings: [{radius_mm: .nan, width_mm: 20}]\n",
                 "rings[0].radius_mm: nan is not a finite number"),
    "infinite nested squares": ("vl_pad: 1\nnested_squares: [{sizes_mm: [.inf, 50]}]\n",
                                "nested_squares[0].sizes_mm[0]: inf is not a finite number"),
}


def _one_error_line(result, words):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    assert words in lines[0], lines[0]


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_pad_files(tmp_path, case):
    text, words = BAD_FILES[case]
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "bad.yaml").write_text(text)
    result = run([os.path.join("in", "bad.yaml"), "-o", "out.pdf", "--png"], tmp_path)
    _one_error_line(result, words)
    assert "bad.yaml" in result.stderr
    assert sorted(os.listdir(tmp_path)) == ["in"] and os.listdir(tmp_path / "in") == ["bad.yaml"]


@pytest.mark.parametrize("args, words", [
    (["nope", "-o", "p.pdf"], "unknown pad 'nope'"),
    (["aruco-8", "-o", "missing/p.pdf"], "no such directory"),
    (["aruco-8", "-o", "afile/p.pdf"], "not a directory"),
    (["aruco-8", "-o", "adir"], "must be a .pdf"),
    (["aruco-8", "-o", "p.png"], "must be a .pdf"),
    (["aruco-8", "-o", "adir.pdf"], "it is a directory"),
    (["aruco-8", "-o", "p.pdf", "--page", "b5"], "--page"),
    (["aruco-8", "-o", "p.pdf", "--page", "100x100mm"], "scale bar"),
    (["aruco-8", "-o", "p.pdf", "--page", "300x40mm"], "--page"),
    (["aruco-8", "-o", "p.pdf", "--overlap-mm", "1"], "--overlap-mm"),
    (["aruco-8", "-o", "p.pdf", "--dpi", "0"], "--dpi"),
    (["aruco-8", "--board", "charuco", "-o", "p.pdf"], "not both"),
    (["aruco-8", "--squares", "7x5", "-o", "p.pdf"], "--board"),
    (["-o", "p.pdf"], "aruco-8"),
    (["--board", "hexagon", "--squares", "7x5", "--square-size", "30mm"], "unknown board"),
    (["--board", "charuco", "--squares", "7x5", "--square-size", "30mm"], "--marker-size"),
    (["--board", "charuco", "--squares", "7x5", "--square-size", "30mm", "--marker-size", "35mm"],
     "smaller than the square"),
    (["--board", "chessboard", "--squares", "2x2", "--square-size", "30mm"], "at least 3x3"),
    (["--board", "banana"], "--board: unknown board 'banana' (known: charuco, chessboard)"),
    (["--board", "Banana", "--squares", "7x5"], "--board: unknown board 'Banana'"),
    (["aruco-8", "-o", "p.pdf", "--page", "100000x100000mm"],
     "--page: '100000x100000mm': a page side may be at most 5080 mm"),
    (["aruco-8", "-o", "p.pdf", "--page", "5081x300mm"], "at most 5080 mm"),
    (["--board", "chessboard", "--squares", "500x500", "--square-size", "10mm"],
     "--squares: '500x500': at most 50 squares a side"),
    (["--board", "charuco", "--squares", "7x51", "--square-size", "10mm", "--marker-size", "7mm"],
     "at most 50 squares a side"),
    (["--board", "chessboard", "--squares", "7x5", "--square-size", "thirty"], "not a length"),
    (["--board", "charuco", "--squares", "40x40", "--square-size", "30mm", "--marker-size", "20mm",
      "--dict", "4x4_50"], "needs 800"),
])
def test_bad_input_is_one_error_line_and_no_files(tmp_path, args, words):
    (tmp_path / "afile").write_text("")
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir.pdf").mkdir()
    result = run(args, tmp_path)
    _one_error_line(result, words)
    assert sorted(os.listdir(tmp_path)) == ["adir", "adir.pdf", "afile"]
    assert os.listdir(tmp_path / "adir") == [] and os.listdir(tmp_path / "adir.pdf") == []
