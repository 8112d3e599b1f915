import json
import shutil

import pytest
from typer.testing import CliRunner

from vlcli.cli import app


@pytest.fixture(scope="session")
def flight_log(tmp_path_factory):
    """One short `vl land --sim` landing (kf filter, 640x360, from 3 m, speedup max) recorded
    with --log-dir, shared by every replay test; tests that change it work on a copy."""
    log_dir = tmp_path_factory.mktemp("flight") / "run"
    result = CliRunner().invoke(app, [
        "land", "--sim", "--json", "--log-dir", str(log_dir), "--filter", "kf",
        "--start-height-m", "3", "--seed", "3", "--speedup", "max",
        "--set", "camera.width_px=640", "--set", "camera.height_px=360"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout.splitlines()[-1])["landed"]
    return log_dir


@pytest.fixture
def flight_copy(flight_log, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(flight_log, copy)
    return copy
