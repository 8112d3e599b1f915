"""Scenarios from YAML and flags: defaults, overrides, and one clear line for each problem."""

import math

import pytest

from vlcli.errors import InputError
from vlcli.sim.scenario import Scenario, load_scenario, parse_set_option, scenario_from_dict


def test_defaults_are_a_calm_day_at_sitl_s_field():
    s = load_scenario()
    assert s == Scenario()
    assert s.pad.name == "aruco-8" and s.wind.speed_mps == 0.0
    assert (s.origin.lat_deg, s.origin.lon_deg) == (-35.363261, 149.165230)
    assert math.isnan(s.faults.dropout_at_s) and math.isnan(s.faults.mode_change_at_s)


def test_file_then_flags(tmp_path):
    path = tmp_path / "windy.yaml"
    path.write_text("seed: 7\npad: {name: aruco-nested, north_m: 3, yaw_deg: 30}\n"
                    "wind: {speed_mps: 4, from_deg: 270}\nfaults: {dropout_at_s: 20, "
                    "dropout_s: 3, mode_change_at_s: 30, mode_change_to: rtl}\n")
    s = load_scenario(path, {"wind.speed_mps": 6, "camera.rate_hz": 30})
    assert s.seed == 7 and s.pad.name == "aruco-nested" and s.pad.north_m == 3.0
    assert s.wind.speed_mps == 6.0 and s.wind.from_deg == 270.0 and s.camera.rate_hz == 30.0
    assert s.faults.dropout_at_s == 20.0 and s.faults.mode_change_to == "rtl"


@pytest.mark.parametrize("text, message", [
    ("wind: {sped_mps: 3}", "windy.yaml: wind.sped_mps: unknown field (known: speed_mps, from_deg,"
                            " gust_mps)"),
    ("wind: {speed_mps: 90}", "windy.yaml: wind.speed_mps: 90 is out of range [0, 25]"),
    ("seed: 1.5", "windy.yaml: seed: 1.5 is not a whole number"),
    ("camera: {rate_hz: fast}", "windy.yaml: camera.rate_hz: 'fast' is not a number"),
    ("vehicle: {plnd_enabled: maybe}",
     "windy.yaml: vehicle.plnd_enabled: 'maybe' is not true or false"),
    ("faults: {mode_change_to: ACRO}", "windy.yaml: faults.mode_change_to: 'ACRO' is not one of "
                                       "STABILIZE, GUIDED, LOITER, RTL, LAND"),
    ("rangefinder: {min_m: 5, max_m: 4}",
     "windy.yaml: rangefinder.min_m: 5 is not below max_m (4)"),
    ("pad: {name: nowhere}", "windy.yaml: pad.name: unknown pad 'nowhere'"),
    ("camera: {floor: lava}", "windy.yaml: camera.floor: 'lava' is not one of asphalt, grass, "
                              "concrete"),
    ("bogus: 1", "windy.yaml: bogus: unknown field (known: seed, start, pad,"),
    ("wind: 3", "windy.yaml: wind: expected a mapping of fields, got 3"),
    ("- 1\n- 2", "windy.yaml: a scenario file is a mapping of sections"),
    ("wind: {speed_mps: [1", "windy.yaml: invalid YAML at line 1"),
])
def test_bad_scenarios_name_file_field_and_value(tmp_path, text, message):
    path = tmp_path / "windy.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as exc:
        load_scenario(path)
    assert str(exc.value).replace(str(tmp_path) + "/", "").startswith(message)
    assert exc.value.exit_code == 2


def test_every_problem_is_reported_at_once():
    with pytest.raises(InputError) as exc:
        scenario_from_dict({"wind": {"speed_mps": -1}, "noise": {"gyro": 1}}, source="s.yaml")
    assert str(exc.value).startswith("s.yaml: 2 problems: wind.speed_mps: -1 is out of range")


def test_missing_file():
    with pytest.raises(InputError, match="nope.yaml: no such file"):
        load_scenario("nope.yaml")


def test_set_option():
    assert parse_set_option("wind.speed_mps=3.5") == ("wind.speed_mps", 3.5)
    assert parse_set_option("faults.mode_change_to=LAND") == ("faults.mode_change_to", "LAND")
    with pytest.raises(InputError, match="--set: 'wind' : expected SECTION.FIELD=VALUE"
                       .replace(" : ", ": ")):
        parse_set_option("wind")


def test_real_world_is_off_by_default_and_its_fields_are_checked():
    assert load_scenario(None).real_world.enabled is False
    on = load_scenario(None, {"real_world.enabled": True, "real_world.light_level": 0.05})
    assert on.real_world.enabled and on.real_world.light_level == 0.05
    with pytest.raises(InputError, match=r"real_world.pad_page: 'b7'"):
        load_scenario(None, {"real_world.pad_page": "b7"})
    with pytest.raises(InputError, match=r"real_world.light_level: 0 is out of range"):
        load_scenario(None, {"real_world.light_level": 0})
    with pytest.raises(InputError, match=r"real_world.rolling_shutter_ms: .*finite"):
        load_scenario(None, {"real_world.rolling_shutter_ms": float("nan")})


def test_pad_motion_is_still_by_default_and_reads_from_a_file(tmp_path):
    assert load_scenario(None).pad.motion.kind == "none"
    path = tmp_path / "truck.yaml"
    path.write_text("pad: {north_m: 2, motion: {kind: circle, speed_mps: 4.2, radius_m: 20,"
                    " clockwise: false, start_s: 12}}\n")
    m = load_scenario(path).pad.motion
    assert (m.kind, m.speed_mps, m.radius_m, m.clockwise, m.start_s) == \
        ("circle", 4.2, 20.0, False, 12.0)


@pytest.mark.parametrize("motion, message", [
    ({"kind": "boat"}, "pad.motion.kind: 'boat' is not one of none, straight, circle, stop-go, "
                       "deck"),
    ({"speed_mps": 2}, "pad.motion.speed_mps: 2 with pad.motion.kind none"),
    ({"kind": "straight", "heave_m": 0.5}, "pad.motion.heave_m: 0.5 needs pad.motion.kind deck"),
    ({"kind": "deck", "period_s": 0.2}, "pad.motion.period_s: 0.2 is out of range [1, 60]"),
    ({"kind": "straight", "speed_mps": float("nan")},
     "pad.motion.speed_mps: nan is not a finite number"),
    ({"kind": "circle", "speed_mps": 20, "radius_m": 5},
     "pad.motion.radius_m: 5 m at 20 m/s is a turn no vehicle drives"),
    ({"kind": "straight", "sped_mps": 2}, "pad.motion.sped_mps: unknown field (known: kind,"),
])
def test_bad_pad_motion_is_one_line_naming_the_key(motion, message):
    with pytest.raises(InputError) as exc:
        scenario_from_dict({"pad": {"motion": motion}}, source="s.yaml")
    assert str(exc.value).startswith("s.yaml: " + message)
    assert "\n" not in str(exc.value)
