"""The one YAML loader: YAML 1.2 floats (``1e12`` is a number) in every file vl reads, and a
file that is no YAML, not text, or nested thousands deep is one input error naming the file."""

import math
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

import vlcli
from vlcli.camera.file import load_camera
from vlcli.cli import app
from vlcli.errors import InputError
from vlcli.pad.board import load_board_file
from vlcli.pad.file import load_pad_file
from vlcli.sim.scenario import load_scenario, parse_set_option
from vlcli.yaml_file import load_yaml_file, parse_yaml

PRESETS = Path(vlcli.__file__).parent / "camera" / "presets"


@pytest.mark.parametrize("text, value", [
    ("1e12", 1e12), ("1E12", 1e12), ("1.5e3", 1500.0), ("2E-3", 0.002), ("-1e-3", -0.001),
    ("+3e0", 3.0), (".5e1", 5.0), ("1.0e5", 1e5),  # YAML 1.1 reads all of these as text
    ("1.5e+3", 1500.0), ("1_000.5", 1000.5), ("12", 12), ("0x1f", 31), ("1e", "1e"),
    ("e12", "e12"), ('"1e12"', "1e12"), ("1e12x", "1e12x"),
])
def test_floats_as_yaml_1_2_reads_them(text, value):
    got = parse_yaml(f"v: {text}")["v"]
    assert got == value and type(got) is type(value)


def test_nan_and_inf_still_read_as_floats_for_the_fields_to_refuse():
    got = parse_yaml("a: .nan\nb: -.inf\nc: .Inf")
    assert math.isnan(got["a"]) and got["b"] == -math.inf and got["c"] == math.inf


def test_the_loader_leaves_pyyaml_s_own_safe_loader_alone():
    import yaml

    assert yaml.safe_load("v: 1e12") == {"v": "1e12"}


def test_every_project_file_reads_an_exponent_as_a_number(tmp_path):
    pad = tmp_path / "pad.yaml"
    pad.write_text("vl_pad: 1\nname: e\ndictionary: 6x6_250\nextent_mm: [4e2, 4e2]\n"
                   "markers:\n  - {id: 1, size_mm: 1.2e2, center_mm: [0, 0]}\n")
    (marker,) = load_pad_file(pad).markers
    assert marker.size_m == pytest.approx(0.12, abs=1e-12)

    board = tmp_path / "board.yaml"
    board.write_text("board: chessboard\nsquares: [7, 5]\nsquare_size_mm: 2.5e1\n")
    assert load_board_file(board).square_m == pytest.approx(0.025, abs=1e-12)

    camera = tmp_path / "camera.yaml"
    camera.write_text((PRESETS / "seed-002.yaml").read_text()
                      .replace("912.5796", "9.125796e2").replace("909.4341", "9.094341E+2"))
    cam = load_camera(camera)
    assert (cam.fx, cam.fy) == pytest.approx((912.5796, 909.4341), abs=1e-9)

    scenario = tmp_path / "scenario.yaml"
    scenario.write_text("camera: {rate_hz: 3e1}\nwind: {speed_mps: 4E0}\n")
    s = load_scenario(scenario)
    assert (s.camera.rate_hz, s.wind.speed_mps) == (30.0, 4.0)
    assert parse_set_option("wind.speed_mps=2e0") == ("wind.speed_mps", 2.0)


DEEP = "[" * 5000 + "]" * 5000


@pytest.mark.parametrize("load", [load_pad_file, load_board_file, load_camera, load_scenario,
                                  load_yaml_file])
def test_yaml_nested_thousands_deep_is_an_input_error_naming_the_file(tmp_path, load):
    path = tmp_path / "deep.yaml"
    path.write_text("a: " + DEEP + "\n")
    with pytest.raises(InputError) as exc:
        load(path)
    assert str(exc.value) == f"{path}: invalid YAML: nested too deeply to read"
    assert exc.value.exit_code == 2


@pytest.mark.parametrize("load", [load_pad_file, load_board_file, load_scenario])
def test_a_binary_file_is_an_input_error_naming_the_file(tmp_path, load):
    path = tmp_path / "binary.yaml"
    path.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(InputError) as exc:
        load(path)
    assert str(exc.value).startswith(f"{path}: ") and exc.value.exit_code == 2
    assert "not a text file" in str(exc.value) or "invalid YAML" in str(exc.value)


@pytest.mark.parametrize("text, said", [
    ("a: 2026-13-45", "invalid YAML value: month must be in 1..12"),
    ("a: !!float abc", "invalid YAML value: could not convert string to float: 'abc'"),
    ("a: [1, 2", "invalid YAML at line 1, column 9: expected ',' or ']'"),
])
def test_values_the_constructors_refuse_are_input_errors(text, said):
    with pytest.raises(InputError) as exc:
        parse_yaml(text, "f.yaml")
    assert str(exc.value).startswith(f"f.yaml: {said}")


@pytest.mark.parametrize("args", [
    ["sim", "--scenario", "{}"],
    ["land", "--sim", "--scenario", "{}", "--log-dir", "{log}"],
    ["calibrate", "{img}", "--board", "{}", "-o", "{out}"],
    ["make-pad", "{}", "-o", "{out}"],
    ["locate", "{img}", "--pad", "aruco-8", "--camera", "{}"],
])
def test_the_commands_say_one_line_for_a_deep_or_binary_file(tmp_path, args):
    deep, binary = tmp_path / "deep.yaml", tmp_path / "binary.yaml"
    deep.write_text(DEEP)
    binary.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    img = tmp_path / "img.png"
    img.write_bytes(b"")
    for path in (deep, binary):
        line = [a.format(path, out=tmp_path / "out.pdf", img=img, log=tmp_path / "log")
                for a in args]
        result = CliRunner().invoke(app, line)
        assert result.exit_code == 2, (line, result.output)
        assert result.output.startswith(f"error: {path}: ")
        assert len(result.output.strip().splitlines()) == 1, result.output
        assert not (tmp_path / "out.pdf").exists() and not (tmp_path / "log").exists()


def test_no_yaml_reader_in_vlcli_bypasses_the_loader():
    root = Path(vlcli.__file__).parent
    calls = re.compile(r"yaml\.(safe_load|load|full_load|unsafe_load|load_all|safe_load_all)\(")
    found = [str(p.relative_to(root)) for p in root.rglob("*.py")
             if p.name != "yaml_file.py" and calls.search(p.read_text(encoding="utf-8"))]
    assert found == []
