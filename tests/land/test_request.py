"""One `vl land` run as asked: checked whole before anything is made, and recorded whole."""

import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.land.log import Log
from vlcli.land.events import NullSink
from vlcli.land.request import LandRequest, land


def test_a_sim_log_records_the_camera_the_simulator_renders(tmp_path):
    """Without --camera the simulator's own camera is the model: camera.yaml says which."""
    log_dir = tmp_path / "run"
    request = LandRequest(sim=True, log_dir=log_dir, world={"seed": 4},
                          set_=["camera.width_px=640", "camera.height_px=360",
                                "vehicle.plnd_enabled=false"])
    with pytest.raises(InputError, match="PLND_ENABLED"):  # refused at preflight: quick
        land(request, lambda recorder: NullSink())
    camera = Log(log_dir).camera()
    assert (camera.width_px, camera.height_px) == (640, 360)
    from vlcli.camera.file import load_camera

    expected = load_camera("seed-002").scaled(640, 360)
    np.testing.assert_allclose(camera.K, expected.K, rtol=1e-9)
    np.testing.assert_allclose(camera.D, expected.D, rtol=1e-9)


@pytest.mark.parametrize("request_, field", [
    (LandRequest(sim=True, world={"gust_mps": -1.0}), "--gust-mps"),
    (LandRequest(sim=True, speedup="0"), "--speedup"),
    (LandRequest(sim=True, engage="later"), "--engage"),
    (LandRequest(sim=True, no_gps=True, strategy="servo", law="q"), "--law"),
    (LandRequest(sim=True, detector="nonesuch"), "--detector"),
    (LandRequest(sim=True, filter_="nonesuch"), "--filter"),
])
def test_a_refused_request_leaves_no_log_behind(tmp_path, request_, field):
    log_dir = tmp_path / "run"
    with pytest.raises(InputError) as refused:
        land(LandRequest(**{**request_.__dict__, "log_dir": log_dir}), lambda r: NullSink())
    assert refused.value.field == field
    assert not log_dir.exists()


@pytest.mark.parametrize("request_, field, says", [
    (LandRequest(sim=True, source="0"), "--source", "--sim renders its own camera"),
    (LandRequest(sim=True, signing_key="key.bin"), "--signing-key", "unsigned"),
    # --engage auto waits for the pilot's LAND, which nothing in the simulator gives
    (LandRequest(sim=True, engage="auto"), "--engage", "--mode-change-to LAND"),
    (LandRequest(sim=True, engage="auto", world={"mode_change_at_s": 20.0}), "--engage",
     "--mode-change-to LAND"),  # the default mode change is to LOITER
])
def test_sim_refuses_what_it_would_ignore_or_never_finish(tmp_path, request_, field, says):
    log_dir = tmp_path / "run"
    with pytest.raises(InputError, match=says) as refused:
        land(LandRequest(**{**request_.__dict__, "log_dir": log_dir}), lambda r: NullSink())
    assert refused.value.field == field
    assert not log_dir.exists()


def test_sim_engage_auto_with_the_simulated_pilot_landing_is_flown(tmp_path):
    from vlcli.land.request import _check_someone_lands
    from vlcli.sim.scenario import load_scenario

    _check_someone_lands(load_scenario(None, {"faults.mode_change_at_s": 20.0,
                                              "faults.mode_change_to": "LAND"}))
    _check_someone_lands(load_scenario(None, {"faults.mode_change_at_s": 20.0,
                                              "faults.mode_change_to": "AUTO.PRECLAND",
                                              "vehicle.autopilot": "px4"}))


def test_a_run_refused_at_preflight_records_why(tmp_path):
    """Refused after connecting (the autopilot's parameters): the log is kept, and its last
    event and end.json say why it ends there (docs/logs.md)."""
    log_dir = tmp_path / "run"
    request = LandRequest(sim=True, log_dir=log_dir, world={"seed": 4},
                          set_=["camera.width_px=640", "camera.height_px=360",
                                "vehicle.plnd_enabled=false"])
    with pytest.raises(InputError) as refused:
        land(request, lambda recorder: NullSink())
    log = Log(log_dir)
    last = log.events()[-1]
    assert last.kind == "abort" and last.data == {"cause": "refused",
                                                  "error": str(refused.value)}
    assert "PLND_ENABLED=1" in last.reason
    assert log.end["stopped_by"] == {"cause": "refused", "reason": str(refused.value)}
    assert log.end["errors"] == [str(refused.value)]
