"""`vl land --tracking` tracks the pad (off by default); --no-tracking searches every frame
whole (tests/replay/test_replay_log.py: a replay does as the flight did)."""

import dataclasses
import re

import pytest
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.errors import InputError
from vlcli.land.events import NullSink
from vlcli.land.log import Log
from vlcli.land.request import LandRequest, land
from vlcli.pipeline.pipeline import Pipeline


@pytest.mark.parametrize("tracking", [True, False])
def test_the_pipeline_is_built_tracking_or_not_and_the_log_says_which(tmp_path, monkeypatch,
                                                                      tracking):
    built = []
    original = Pipeline.from_plugins.__func__

    def spy(cls, *args, **kwargs):
        pipeline = original(cls, *args, **kwargs)
        built.append(pipeline)
        return pipeline

    monkeypatch.setattr(Pipeline, "from_plugins", classmethod(spy))
    request = LandRequest(sim=True, log_dir=tmp_path / "run", tracking=tracking,
                          world={"seed": 4},
                          set_=["camera.width_px=640", "camera.height_px=360",
                                "vehicle.plnd_enabled=false"])
    with pytest.raises(InputError, match="PLND_ENABLED"):  # refused at preflight: quick
        land(request, lambda recorder: NullSink())
    assert built and all((p.tracker is not None) == tracking for p in built)
    assert Log(tmp_path / "run").config["tracking"] is tracking


def test_tracking_is_opt_in():
    # its corners from half-size regions are not the whole-frame search's to the bit: a flight
    # searches whole frames unless asked, so its replay gives its numbers back exactly
    assert dataclasses.fields(LandRequest)[[f.name for f in dataclasses.fields(LandRequest)]
                                           .index("tracking")].default is False
    result = CliRunner().invoke(app, ["land", "--help"], env={"COLUMNS": "200"})
    assert "Off by default" in re.sub(r"[\s│]+", " ", result.output)


def test_land_and_replay_offer_no_tracking():
    for command in ("land", "replay"):
        result = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "200"})
        assert "--no-tracking" in result.output, command
