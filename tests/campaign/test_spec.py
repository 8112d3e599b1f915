"""Conditions as typed and drawn: each trial's from its seed alone, bench/land.py's trials
exactly as it drew them; bad input is one error line, exit 2, nothing written."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.campaign.draw import trial_conditions
from vlcli.campaign.spec import CampaignSpec, Condition, parse_condition, spec_from
from vlcli.cli import app
from vlcli.errors import InputError


@pytest.mark.parametrize("value, kind, values", [
    ("3", "fixed", (3.0,)), (2.5, "fixed", (2.5,)), ("0..5", "range", (0.0, 5.0)),
    ("1,2.5,4", "choice", (1.0, 2.5, 4.0)), ([1, 2], "choice", (1.0, 2.0)),
    ({"min": 1, "max": 2}, "range", (1.0, 2.0)), (" 2 .. 3 ", "range", (2.0, 3.0)),
])
def test_a_condition_is_a_number_a_range_or_a_list(value, kind, values):
    assert parse_condition(value, "--x") == Condition(kind, values)


def test_bench_land_s_trials_are_drawn_as_it_always_drew_them():
    """docs/performance.md's landing tables stay reproducible: the campaign's default
    conditions give bench/land.py's old trial(seed) bit for bit (its code, copied here)."""
    spec = CampaignSpec(trials=30, seed=100)
    for trial in range(30):
        seed = 100 + trial
        rng = np.random.default_rng([seed, 2026])
        r, a = 2.0 * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
        old = {"pad.north_m": r * math.cos(a), "pad.east_m": r * math.sin(a),
               "wind.speed_mps": float(rng.uniform(0, 5)),
               "wind.from_deg": float(rng.uniform(0, 360)),
               "wind.gust_mps": float(rng.uniform(0, 1.5))}
        height = float(rng.uniform(3, 8))
        c = trial_conditions(spec, trial)
        assert c["seed"] == seed and c["start_height_m"] == height
        assert (c["pad_north_m"], c["pad_east_m"]) == (old["pad.north_m"], old["pad.east_m"])
        assert (c["wind_mps"], c["wind_from_deg"], c["gust_mps"]) == (
            old["wind.speed_mps"], old["wind.from_deg"], old["wind.gust_mps"])


def test_fixing_one_condition_leaves_the_others_where_they_were():
    free = CampaignSpec(trials=5, seed=3)
    fixed = spec_from({"trials": 5, "seed": 3, "wind_mps": "2", "latency_ms": "0..100"})
    for t in range(5):
        a, b = trial_conditions(free, t), trial_conditions(fixed, t)
        assert b["wind_mps"] == 2.0 and 0 <= b["latency_ms"] <= 100
        assert {k: v for k, v in a.items() if k not in ("wind_mps", "latency_ms")} == \
            {k: v for k, v in b.items() if k not in ("wind_mps", "latency_ms")}


def test_a_choice_takes_each_value():
    spec = spec_from({"trials": 200, "start_height_m": "2,4,6"})
    drawn = [trial_conditions(spec, t)["start_height_m"] for t in range(200)]
    assert set(drawn) == {2.0, 4.0, 6.0}
    assert min(drawn.count(v) for v in (2.0, 4.0, 6.0)) > 40


def test_the_offset_ring_is_drawn_over_its_area():
    spec = spec_from({"trials": 2000, "offset_m": "1..2"})
    r = np.array([trial_conditions(spec, t)["offset_m"] for t in range(2000)])
    assert r.min() >= 1 and r.max() <= 2
    # uniform over the ring's area: P(r < 1.5) = (1.5^2 - 1) / (4 - 1)
    assert abs(np.mean(r < 1.5) - 1.25 / 3) < 0.03
    c = trial_conditions(spec, 7)
    assert math.hypot(c["pad_north_m"], c["pad_east_m"]) == pytest.approx(c["offset_m"])


@pytest.mark.parametrize("given, message", [
    ({"wind_mps": "5..1"}, "--wind-mps: '5..1': the range's low end is above its high end"),
    ({"wind_mps": "nan"}, "--wind-mps: nan is not a finite number"),
    ({"wind_mps": "0..inf"}, "--wind-mps: inf is not a finite number"),
    ({"wind_mps": "0..30"}, "--wind-mps: 30 is out of range [0, 25]"),
    ({"wind_mps": "a..b"}, "--wind-mps: 'a..b': 'a' is not a number"),
    ({"latency_ms": "-5"}, "--latency-ms: -5 is out of range"),
    ({"start_height_m": "0"}, "--start-height-m: 0 is out of range (0,"),
    ({"packet_loss_percent": "0,200"}, "--packet-loss-percent: 200 is out of range [0, 100]"),
    ({"baseline": "camera"}, "--baseline: 'camera' is not none or truth"),
    ({"world": "mars"}, "--world: 'mars' is not ideal or real"),
    ({"trials": 0}, "--trials: 0 is out of range [1, 1e+06]"),
    ({"miss_m": 0.0}, "--miss-m: 0 is out of range (0, 100]"),
])
def test_bad_values_name_the_option(given, message):
    with pytest.raises(InputError) as info:
        spec_from(given)
    assert str(info.value).startswith(message), str(info.value)


@pytest.mark.parametrize("args, message", [
    (["--wind-mps", "3..1"], "error: --wind-mps: '3..1': the range's low end is above"),
    (["--exposure", "nan"], "error: --exposure: nan is not a finite number"),
    (["--strategy", "teleport"], "error: --strategy:"),
    (["--detector", "nope"], "error: --detector:"),
    (["--autopilot", "inav"], "error: --autopilot: 'inav' is not ardupilot or px4"),
    (["--mount", "1,2"], "error: --mount:"),
    (["--camera", "missing.yaml"], "error: --camera:"),
    (["--set", "camera.rate_hz=999"], "error: camera.rate_hz: 999"),
    (["--set", "wind.speed_mps=3"], "error: --set: wind.speed_mps is a condition each trial "
                                    "draws: give --wind-mps"),
    (["--scheduler", "udp://x:1"], "error: --scheduler: 'udp://x:1' is not local:N"),
    (["--resume", "nowhere"], "error: nowhere: not a campaign directory"),
])
def test_bad_options_are_one_error_line_and_write_nothing(tmp_path, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["campaign", "--trials", "2", *args])
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines() == [result.output.strip().splitlines()[-1]]
    assert result.output.strip().startswith(message), result.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text, message", [
    ("trials: [1", "c.yaml"),
    ("- 1\n- 2", "c.yaml: a campaign file is a mapping"),
    ("trials: 2\nwinds: 3", "c.yaml: unknown keys winds"),
    ("conditions: {wind_mps: 4..2}", "c.yaml: wind_mps: '4..2': the range's low end"),
    ("conditions: {wind_mps: {min: 0, max: .nan}}", "c.yaml: wind_mps: nan is not a finite"),
    ("trials: two", "c.yaml: trials: 'two' is not a whole number"),
])
def test_a_bad_campaign_file_is_one_error_line(tmp_path, monkeypatch, text, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.yaml").write_text(text)
    result = CliRunner().invoke(app, ["campaign", "c.yaml"])
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert "\n" not in line and line.startswith("error: " + message), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


def test_a_campaign_file_then_options(tmp_path):
    from vlcli.campaign.run import campaign_spec

    (tmp_path / "c.yaml").write_text(
        "trials: 50\nseed: 9\nbaseline: truth\nset: {camera.rate_hz: 10}\n"
        "conditions: {wind_mps: [0, 5], start_height_m: {min: 2, max: 4}, gust_mps: 0.5}\n")
    spec = campaign_spec(tmp_path / "c.yaml", {"trials": 10, "wind_mps": "1..2"})
    assert (spec.trials, spec.seed, spec.baseline, spec.sets) == (10, 9, "truth",
                                                                  ("camera.rate_hz=10",))
    assert spec.condition("wind_mps") == Condition("range", (1.0, 2.0))
    assert spec.condition("start_height_m") == Condition("range", (2.0, 4.0))
    assert spec.condition("gust_mps") == Condition("fixed", (0.5,))


def test_the_spec_written_reads_back_the_same(tmp_path):
    from vlcli.campaign.run import read_spec, write_spec

    spec = spec_from({"trials": 7, "seed": 11, "wind_mps": "0.1..0.30000000000000004",
                      "start_height_m": "1,2.5", "noise_sigma": "3", "sets": ["a.b=1"]})
    write_spec(tmp_path, spec)
    assert read_spec(tmp_path) == spec
    assert read_spec(tmp_path, trials=9).trials == 9
    with pytest.raises(InputError, match="--trials: 5 is fewer than the campaign's 7"):
        read_spec(tmp_path, trials=5)
