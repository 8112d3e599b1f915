import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from vlcli.land.jsonable import dumps, from_json, to_json
from vlcli.land.events import Event, Status
from vlcli.types import Measurement, PoseEstimate


def roundtrip(value):
    return from_json(json.loads(dumps(value)))


def pose():
    rng = np.random.default_rng(3)
    return PoseEstimate(np.linalg.qr(rng.normal(size=(3, 3)))[0], rng.normal(size=3),
                        np.diag(rng.random(6)), (4, 9), 0.2, "lmve", notes=("refined",))


def test_nested_dataclasses_come_back_equal_to_the_last_bit():
    m = Measurement(1.5, pose(), np.eye(3), np.eye(3)[::-1].copy(), np.array([0.1, 0, 0.05]),
                    rangefinder_m=None)
    got = roundtrip(m)
    assert isinstance(got, Measurement) and isinstance(got.pose, PoseEstimate)
    for name in ("R_ned_body", "R_body_cam", "t_body_cam_m"):
        assert np.array_equal(getattr(got, name), getattr(m, name))
    for name in ("R_pad_cam", "t_pad_cam_m", "covariance"):
        assert np.array_equal(getattr(got.pose, name), getattr(m.pose, name))
    assert got.pose.marker_ids == (4, 9) and got.pose.notes == ("refined",)
    assert got.rangefinder_m is None and got.t_s == 1.5


def test_events_and_status_come_back_equal():
    e = Event(2.0, "state", "why", state="a", previous="b", data={"k": [1, 2]})
    s = Status(3.0, "a", position_ned_m=(1.0, 2.0, 3.0), marker_ids=(5,), armed=True)
    assert roundtrip(e) == e and roundtrip(s) == s


def test_non_finite_numbers_are_null_and_read_back_as_nan():
    a = np.array([[1.0, np.nan], [np.inf, -np.inf]])
    assert dumps({"a": a, "x": float("nan")}) == '{"a":[[1.0,null],[null,null]],"x":null}'
    p = PoseEstimate(np.eye(3), np.array([np.nan, 1.0, 2.0]), np.eye(6), (), 0.0, "x")
    got = roundtrip(p)
    assert math.isnan(got.t_pad_cam_m[0]) and list(got.t_pad_cam_m[1:]) == [1.0, 2.0]


def test_numpy_scalars_keys_and_tuples_become_plain_json():
    value = {1: np.float32(0.5), "b": (np.int16(3), np.bool_(False)), "c": np.arange(3)}
    assert to_json(value) == {"1": 0.5, "b": [3, False], "c": [0, 1, 2]}
    assert type(to_json(np.int64(7))) is int and type(to_json(np.float64(1.0))) is float


def test_unknown_types_are_refused_and_unknown_dataclasses_stay_dicts():
    with pytest.raises(TypeError, match="cannot write object as JSON"):
        to_json({"x": object()})

    @dataclass
    class Other:
        v: np.ndarray

    assert roundtrip(Other(np.ones(2))) == {"_type": "Other", "v": [1.0, 1.0]}
    assert from_json(to_json(Other(np.ones(2))), types={"Other": Other}).v.tolist() == [1.0, 1.0]


def test_telemetry_records_come_back_as_themselves():
    from vlcli.mavlink.telemetry import Attitude, Rangefinder, Telemetry

    tel = Telemetry(attitude=Attitude(1.0, 2.0, 0.1, -0.2, 3.0), vehicle_time_s=2.0,
                    rangefinder=Rangefinder(1.0, 2.0, 1.5, 0.2, 8.0, True))
    assert roundtrip(tel) == tel


def test_an_object_that_no_longer_fits_its_class_stays_a_dict():
    missing = {"_type": "Event", "t_s": 1.0, "kind": "info"}  # no reason
    assert from_json(missing) == missing
    extra = {"_type": "Event", "t_s": 1.0, "kind": "info", "reason": "r", "new_field": 3}
    assert from_json(extra) == Event(1.0, "info", "r")
