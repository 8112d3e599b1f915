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
