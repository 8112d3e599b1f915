"""A plugin that fails at use time is named in one line, whatever the command
(vlcli/plugin_calls.py): raised, returned None or the wrong type."""

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from support import faulty_plugins
from vlcli.cli import app


@pytest.mark.parametrize("how, says", [
    ("raise", "detect() raised RuntimeError: boom at frame 1"),
    ("none", "detect() returned None, not a list of Detection"),
    ("wrong", "detect() returned a str ('markers'), not a list of Detection"),
])
def test_locate_names_the_failing_detector(tmp_path, monkeypatch, how, says):
    faulty_plugins.install(monkeypatch, 1, how)
    image = tmp_path / "blank.png"
    cv2.imwrite(str(image), np.full((360, 640), 200, np.uint8))
    result = CliRunner().invoke(app, ["locate", str(image), "--detector", "faulty"])
    assert result.exit_code == 1
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert errors == [f"error: {image}: detector plugin 'faulty': {says}"]


def test_make_pad_names_a_pad_plugin_that_returns_none(tmp_path, monkeypatch):
    faulty_plugins.install(monkeypatch, 1, "raise")
    out = tmp_path / "pad.pdf"
    result = CliRunner().invoke(app, ["make-pad", "empty-pad", "-o", str(out)])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [
        "error: pad plugin 'empty-pad': factory() returned None, not a Pad"]
    assert not out.exists()


def test_an_estimator_returning_the_wrong_type_is_named():
    from vlcli.errors import PluginError
    from vlcli.estimation.gate import PoseGate

    class Wrong:
        def estimate(self, detections, attitude=None, image_size_px=None):
            return (0.0, 0.0, 1.0)

    gate = PoseGate(Wrong(), None, "wrong")
    with pytest.raises(PluginError, match=r"estimator plugin 'wrong': estimate\(\) returned a "
                                          r"tuple \(\(0.0, 0.0, 1.0\)\), not a PoseEstimate"):
        gate._run(["any markers"], None, (640, 360))
