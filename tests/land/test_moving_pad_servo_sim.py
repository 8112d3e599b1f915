"""Landing on a moving pad in ``vl land --sim`` with the servo and the ``kf`` filter: each
motion type lands on the pad, a pad too fast to follow ends the landing with its reason, a
loss during the chase climbs and searches along the pad's predicted path, and --moving-pad's
preflight (small camera, 3 m: each landing takes ~12 s)."""

import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.land.camera_faults import CameraFaults
from vlcli.land.events import NullSink

SMALL = ["--set", "camera.width_px=320", "--set", "camera.height_px=180",
         "--start-height-m", "3", "--seed", "3", "--set", "pad.motion.start_s=8"]
# the pad sets off as vl takes control (8.2 s after boot): the chase, not the take-off
WORLD = {"camera.width_px": 320, "camera.height_px": 180, "seed": 3, "pad.motion.start_s": 8.0}


def _land(*args, tmp_path):
    result = CliRunner().invoke(app, ["land", "--sim", "--json", "--strategy", "servo",
                                      "--filter", "kf", *SMALL, *args,
                                      "--log-dir", str(tmp_path / "run")])
    lines = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    return result, lines


def test_vl_land_sim_lands_on_a_pad_driving_at_1_mps(tmp_path):
    result, lines = _land("--pad-motion", "straight", "--pad-speed-mps", "1", "--moving-pad",
                          tmp_path=tmp_path)
    assert result.exit_code == 0, result.output
    summary = lines[-1]
    assert summary["landed"] and summary["on_pad"] and summary["touchdown_error_m"] < 0.1
    # --moving-pad read the vehicle's maximum speed from the simulator's WPNAV_SPEED (10 m/s)
    assert any("followed up to 9.0 m/s (WPNAV_SPEED 10 m/s less 1 m/s for the wind)"
               in e["reason"] for e in lines)


@pytest.mark.parametrize("motion", [
    {"pad.motion.kind": "circle", "pad.motion.speed_mps": 2.0, "pad.motion.radius_m": 10.0},
    {"pad.motion.kind": "stop-go", "pad.motion.speed_mps": 2.0},
    {"pad.motion.kind": "deck", "pad.motion.speed_mps": 0.5, "pad.motion.heave_m": 0.4},
], ids=["circle", "stop-go", "deck"])
def test_each_motion_type_lands_on_the_pad(fly, motion):
    summary, sink = fly({**WORLD, **motion}, strategy="servo", filter="kf", start_height_m=3.0)
    assert summary["landed"] and summary["on_pad"], summary
    assert summary["touchdown_error_m"] < 0.1
    if motion["pad.motion.kind"] == "stop-go":
        # on this seed the servo commits to the touchdown 0.33 m up just as the stopped pad
        # drives off again (1 m/s^2), and the fix goes stale in the last decimetres: a
        # committed descent came down 0.31 m behind its centre (then steered back at 1.5 m/s
        # standing on it). The drive-off ends the commitment: up, after it, found, landed.
        searched = [e for e in sink.events if "drove off from under the touchdown" in e.reason]
        assert searched and any("re-acquired" in e.reason for e in sink.events
                                if e.t_s > searched[0].t_s)
    assert summary["contact_speed_mps"] < 1.0  # the deck: not met on its way up


def test_a_pad_too_fast_to_follow_ends_the_landing_with_its_reason(tmp_path):
    result, lines = _land("--pad-motion", "straight", "--pad-speed-mps", "4.2", "--moving-pad",
                          "--max-speed-mps", "4", tmp_path=tmp_path)
    assert result.exit_code == 1, result.output
    summary = lines[-1]
    assert not summary["landed"] and summary["state"] == "released"
    aborts = [e for e in lines if e["event"] == "abort"]
    # the pad speeds up at 1 m/s^2: caught past 3 m/s, held there 1 s
    found = re.match(r"the pad moves at ([0-9.]+) m/s, faster than the vehicle can follow "
                     r"\(3.0 m/s: --max-speed-mps 4 m/s less 1 m/s for the wind\): holding "
                     r"position in GUIDED", aborts[-1]["reason"])
    assert found and 3.0 < float(found.group(1)) <= 4.3, aborts[-1]["reason"]
    assert summary["outcome"] == aborts[-1]["reason"]


class Velocities(NullSink):
    """The events, and the vehicle's velocity at each frame (the pipeline's inputs)."""

    def __init__(self):
        self.events, self.velocities, self.heights = [], [], []

    def event(self, event):
        self.events.append(event)

    def record(self, stream, t_s, item):
        if stream == "inputs" and item["velocity_ned_mps"] is not None:
            self.velocities.append((t_s, item["velocity_ned_mps"]))
        if stream == "truth":
            self.heights.append((t_s, -float(item["p_ned_m"][2])))


def test_a_loss_during_the_chase_climbs_and_searches_along_the_predicted_path(fly):
    sink = Velocities()
    summary, _ = fly({**WORLD, "pad.motion.kind": "straight", "pad.motion.speed_mps": 1.5},
                     sink=sink, strategy="servo", filter="kf", start_height_m=3.0,
                     camera_faults=CameraFaults(target_lost_at_m=2.0, target_lost_s=3.0))
    holds = [e for e in sink.events if e.state == "hold"]
    assert holds and "target lost" in holds[0].reason and "climb 1.0 m" in holds[0].reason
    search = [e for e in sink.events if "searching along its predicted path" in e.reason]
    assert search and search[0].data["pad_velocity_ne_mps"][0] == pytest.approx(1.5, abs=0.3)
    # during the hold the vehicle kept flying along the pad's course, not holding still
    t0 = holds[0].t_s
    back = next(e.t_s for e in sink.events if "re-acquired" in e.reason)
    during = np.array([v for t, v in sink.velocities if t0 + 0.5 < t < back])
    assert len(during) > 5 and np.mean(during[:, 0]) > 0.8
    # ... climbing toward MOVING_SEARCH_HEIGHT_M, 3.5 m (lost at 2 m: the 1 m climb alone
    # reached 2.23 m before the pad was found again; this 3.05 m)
    assert max(h for t, h in sink.heights if t0 < t < back) > 2.8
    assert summary["landed"] and summary["on_pad"] and summary["touchdown_error_m"] < 0.1


@pytest.mark.parametrize("autopilot, setting, words", [
    ("ardupilot", "vehicle.plnd_options=0",
     "--moving-pad: PLND_OPTIONS is 0: set bit 0 (PLND_OPTIONS=1) for a moving pad"),
    ("ardupilot", "vehicle.plnd_options=4",
     "--moving-pad: PLND_OPTIONS is 4: set bit 0 (PLND_OPTIONS=5) for a moving pad"),
    ("px4", "vehicle.ltest_mode=1",
     "--moving-pad: LTEST_MODE is 1 (Stationary): PX4's landing-target estimator takes the "
     "target as still; set LTEST_MODE=0 (Moving) for a moving pad"),
])
def test_moving_pad_precland_preflight_refuses_with_the_parameter_to_set(tmp_path, autopilot,
                                                                         setting, words):
    # against vl sim's parameter server: refused before anything flies, exit 2
    result = CliRunner().invoke(app, ["land", "--sim", "--moving-pad", "--autopilot",
                                      autopilot, "--set", setting, *SMALL,
                                      "--log-dir", str(tmp_path / "run")])
    assert result.exit_code == 2, result.output
    assert words in " ".join(result.output.split())
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text()
              .splitlines()]
    last = events[-1]["value"]
    assert last["kind"] == "abort" and last["data"]["cause"] == "refused"
    assert not any("taking off" in e["value"]["reason"] for e in events)


def test_moving_pad_precland_lands_with_plnd_options_bit_0(tmp_path):
    # kf: a loss is searched for along the pad's predicted path (its velocity estimated)
    result = CliRunner().invoke(app, ["land", "--sim", "--json", "--moving-pad", "--filter",
                                      "kf", "--set", "vehicle.plnd_options=1", "--pad-motion",
                                      "straight",
                                      "--pad-speed-mps", "1", *SMALL,
                                      "--log-dir", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout.splitlines()[-1])
    assert summary["landed"] and summary["on_pad"], summary


def test_moving_pad_servo_needs_a_filter_that_estimates_the_pads_velocity(tmp_path):
    result = CliRunner().invoke(app, ["land", "--sim", "--moving-pad", "--strategy", "servo",
                                      "--log-dir", str(tmp_path / "run")])
    assert result.exit_code == 2 and "--filter kf" in result.output
