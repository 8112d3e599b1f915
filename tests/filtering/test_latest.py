"""The ``none`` filter: the latest measurement, as it is."""

import math

import pytest

from vlcli.filtering.latest import LatestMeasurement
from vlcli.filtering.measurement import pad_fix
from vlcli.types import Measurement


def test_state_is_the_latest_fix_and_goes_stale(flight):
    steps = flight(seed=11, n=10)
    f = LatestMeasurement()
    assert not f.state.valid and f.state.stale_s == math.inf
    for step in steps:
        assert f.update(step.measurement)
        fix = pad_fix(step.measurement, f.config.attitude_sigma_rad)
        assert f.state.position_ned_m == pytest.approx(fix.position_ned_m, abs=0)
        assert f.state.covariance[:3, :3] == pytest.approx(fix.covariance)
        assert f.state.yaw_pad_rad == fix.yaw_pad_rad
    f.predict(steps[-1].t_s + 2.0)
    assert f.state.stale_s == pytest.approx(2.0) and not f.state.valid
    m = steps[0].measurement
    assert not f.update(Measurement(m.t_s, None, m.R_ned_body, m.R_body_cam, m.t_body_cam_m))


def test_rangefinder_gives_the_height_below_takeover(flight):
    steps = flight(seed=12, n=3, start=(0.0, 0.0, 0.3), v0_sigma_mps=0.0, rangefinder_sigma_m=0.0,
                   height_bias_m=0.05)
    f = LatestMeasurement()
    f.update(steps[-1].measurement)
    assert f.state.height_source == "rangefinder"
    assert f.state.height_m == pytest.approx(steps[-1].x_true[2], abs=0.003)
