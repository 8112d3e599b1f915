"""The `vl` entry point itself: help, version, errors."""

import subprocess
import sys

from typer.testing import CliRunner

from vlcli import __version__
from vlcli.cli import app


def test_version():
    result = CliRunner().invoke(app, ["--version"])
    assert result.exit_code == 0 and result.stdout.strip() == f"vl {__version__}"


def test_unknown_command_is_a_usage_error():
    result = CliRunner().invoke(app, ["fly-to-the-moon"])
    assert result.exit_code == 2


def test_python_dash_m_runs_the_cli_without_loading_opencv():
    code = ("import runpy, sys; sys.argv = ['vl', '--help']\n"
            "try:\n    runpy.run_module('vlcli', run_name='__main__')\n"
            "except SystemExit as e:\n    assert e.code in (0, None), e.code\n"
            "heavy = [m for m in ('cv2', 'pymavlink', 'fpdf') if m in sys.modules]\n"
            "print('HEAVY', heavy)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "plugins" in out.stdout
    assert "HEAVY []" in out.stdout


import pytest


@pytest.mark.parametrize("args, line", [
    (["calibrate", "x.png", "-o", "c.yaml", "--model", "bad"],
     "error: --model: 'bad' is not one of 'pinhole', 'rational', 'fisheye' "
     "(see vl calibrate --help)"),
    (["calibrate", "x.png", "-o", "c.yaml", "--video-step", "0"],
     "error: --video-step: must be greater than or equal to 1 (see vl calibrate --help)"),
    (["calibrate", "check"], "error: missing CAMERA (see vl calibrate check --help)"),
    (["locate", "--bogus"], "error: no such option: --bogus (see vl locate --help)"),
    (["sim", "--speedup", "fast"], "error: --speedup: must be a valid number"),
    (["fly-to-the-moon"], "error: no such command 'fly-to-the-moon' (see vl --help)"),
])
def test_typers_own_usage_errors_are_one_error_line_exit_2(args, line):
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(line), result.stderr
    assert result.stdout == ""


def test_no_arguments_still_shows_the_help():
    result = CliRunner().invoke(app, [])
    assert "Usage" in result.output and "error:" not in result.output


def test_an_option_without_its_value_points_to_the_commands_help():
    result = CliRunner().invoke(app, ["locate", "photo.png", "--pad"])
    assert result.exit_code == 2
    assert result.stderr.strip() == ("error: option '--pad' requires an argument "
                                     "(see vl locate --help)")


def test_opencv_and_ffmpeg_print_nothing_of_their_own_before_the_error_line(tmp_path):
    import os

    (tmp_path / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    (tmp_path / "corrupt.mp4").write_bytes(bytes(range(256)) * 8)
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    cases = [(["locate", "corrupt.png", "--camera", "seed-002"], "corrupt.png: cannot read"),
             (["replay", "corrupt.mp4", "--camera", "seed-002"], "corrupt.mp4: cannot open"),
             (["calibrate", "corrupt.mp4", "--squares", "7x5", "--square-size", "30mm",
               "--marker-size", "22mm", "-o", "camera.yaml"], "corrupt.mp4: does not open")]
    for args, words in cases:
        out = subprocess.run([sys.executable, "-m", "vlcli", *args], capture_output=True,
                             text=True, timeout=120, cwd=tmp_path, env=env)
        assert out.returncode == 2, (args, out.stderr)
        lines = out.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0], \
            (args, out.stderr)
