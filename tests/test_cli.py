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
