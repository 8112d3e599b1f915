"""One `vl land` run as asked: checked whole before anything is made, and recorded whole."""

import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.land.log import Log
from vlcli.land.request import LandRequest, land


class Nothing:
    def event(self, event): pass
    def status(self, status): pass
    def frame(self, frame): pass
    def record(self, stream, t_s, item): pass
    def close(self): pass


def test_a_sim_log_records_the_camera_the_simulator_renders(tmp_path):
    """Without --camera the simulator's own camera is the model: camera.yaml says which."""
    log_dir = tmp_path / "run"
    request = LandRequest(sim=True, log_dir=log_dir, world={"seed": 4},
                          set_=["camera.width_px=640", "camera.height_px=360",
                                "vehicle.plnd_enabled=false"])
    with pytest.raises(InputError, match="PLND_ENABLED"):  # refused at preflight: quick
        land(request, lambda recorder: Nothing())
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
])
def test_a_refused_request_leaves_no_log_behind(tmp_path, request_, field):
    log_dir = tmp_path / "run"
    with pytest.raises(InputError) as refused:
        land(LandRequest(**{**request_.__dict__, "log_dir": log_dir}), lambda r: Nothing())
    assert refused.value.field == field
    assert not log_dir.exists()
