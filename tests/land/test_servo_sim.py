"""Servo landings against the built-in simulator, each checked against its truth, and each
fault of docs/land.md's safety table flown with the servo as with precland."""

import pytest
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.land.camera_faults import CameraFaults

OFFSET = {"seed": 2, "pad.north_m": 0.8, "pad.east_m": 0.5}
WINDY = {"seed": 7, "pad.north_m": -1.0, "pad.east_m": 0.9, "wind.speed_mps": 3.0,
         "wind.gust_mps": 1.0, "start.yaw_deg": 60.0}


def _cut(summary):
    return any("Disarming motors" in e["event"] for e in summary["sim_events"])


@pytest.mark.parametrize("law", ["p", "pid"])
def test_servo_lands_on_the_pad_in_wind_and_cuts_the_motors(fly, law):
    summary, sink = fly(WINDY, strategy="servo", controller_config={"law": law})
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1, summary
    assert summary["landing_targets_received"] == 0  # no LANDING_TARGET: vl flew it
    assert any("motor cut" in e.reason for e in sink.events) and _cut(summary)
    assert summary["state"] == "disarmed"


def test_pilot_mode_change_ends_servo_control_at_once(fly):
    summary, sink = fly({**OFFSET, "faults.mode_change_at_s": 11.0,
                         "faults.mode_change_to": "LOITER"}, strategy="servo")
    aborts = [e for e in sink.events if e.kind == "abort"]
    assert aborts and aborts[-1].state == "released" and "LOITER" in aborts[-1].reason
    assert summary["mode"] == "LOITER" and not summary["landed"]
    gcs_modes = [e for e in summary["sim_events"] if "(GCS)" in e["event"] and e["t_s"] > 11.0]
    assert gcs_modes == []


def test_servo_target_lost_at_3_m_climbs_holds_and_retries(fly):
    summary, sink = fly(OFFSET, strategy="servo",
                        camera_faults=CameraFaults(target_lost_at_m=3.0, target_lost_s=4.0))
    holds = [e for e in sink.events if e.state == "hold"]
    assert holds and "target lost" in holds[0].reason and "climb 1.0 m" in holds[0].reason
    assert any("re-acquired: GUIDED" in e.reason for e in sink.events)
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


def test_servo_target_lost_at_0_6_m_hands_the_last_bit_to_land(fly):
    summary, sink = fly(OFFSET, strategy="servo",
                        camera_faults=CameraFaults(target_lost_at_m=0.6, target_lost_s=30.0))
    assert not [e for e in sink.events if e.state == "hold"]
    finals = [e for e in sink.events if e.state == "final" and "lands straight down" in e.reason]
    assert finals and summary["mode"] == "LAND"
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


class Commands:
    """The events and the controller's commands."""

    def __init__(self):
        self.events, self.commands = [], []

    def event(self, event):
        self.events.append(event)

    def record(self, stream, t_s, item):
        if stream == "commands":
            self.commands.append(item)

    def status(self, status):
        pass

    def frame(self, frame):
        pass

    def close(self):
        pass


def test_servo_target_lost_in_the_touchdown_band_keeps_descending_onto_the_pad(fly):
    sink = Commands()
    summary, _ = fly(OFFSET, strategy="servo", sink=sink,
                     camera_faults=CameraFaults(target_lost_at_m=0.2, target_lost_s=30.0))
    assert not [e for e in sink.events if e.state == "hold"]
    band = [c for c in sink.commands if "touchdown" in c.reason]
    assert band and all(c.velocity_ned_mps[2] == pytest.approx(0.4) for c in band)
    assert any("last seen" in c.reason for c in band)  # it went on down blind
    after = sink.commands[sink.commands.index(band[0]):]
    assert not any(c.kind == "velocity" and c.velocity_ned_mps[2] <= 0 for c in after)
    assert summary["mode"] == "LAND" and summary["state"] == "disarmed"  # LAND disarmed it
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


STRONG = {"wind.speed_mps": 5.0, "wind.gust_mps": 1.0, "vehicle.ekf_ready_s": 5.0}


@pytest.mark.parametrize("autopilot, seed, wind_from", [("ardupilot", 120, 250.0),
                                                        ("px4", 124, 40.0)])
def test_servo_lands_within_10_cm_in_5_mps_wind(fly, autopilot, seed, wind_from):
    summary, sink = fly({**STRONG, "seed": seed, "wind.from_deg": wind_from,
                         "vehicle.autopilot": autopilot, "pad.north_m": 0.4,
                         "pad.east_m": -0.3}, strategy="servo", start_height_m=4.0)
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1, summary  # the truth
    assert summary["landing_targets_received"] == 0


def test_servo_lands_within_10_cm_in_5_mps_wind_without_gps_on_px4(fly):
    from vlcli.land.runner import LandOptions

    world = {**STRONG, "seed": 100, "wind.from_deg": 100.0, "vehicle.autopilot": "px4",
             "vehicle.gps": False, "pad.north_m": 0.0, "pad.east_m": 0.0,
             "camera.oversample": 1}
    summary, sink = fly(world, strategy="servo", start_height_m=3.0,
                        options=LandOptions(vision_position=True, hold_s=10.0))
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1, summary  # the truth
    assert summary["vision_received"] == summary["vision_sent"] > 100


def test_servo_link_drop_and_camera_freeze(fly):
    summary, sink = fly({**OFFSET, "faults.dropout_at_s": 11.0, "faults.dropout_s": 3.0},
                        strategy="servo")
    reasons = [e.reason for e in sink.events]
    assert any(r.startswith("link lost") for r in reasons)
    assert any(r.startswith("link regained") for r in reasons)
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1
    summary, sink = fly(OFFSET, strategy="servo",
                        camera_faults=CameraFaults(freeze_at_s=11.0, freeze_s=3.0))
    holds = [e for e in sink.events if e.state == "hold"]
    assert holds and "camera stalled" in holds[0].reason
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


@pytest.mark.parametrize("args, words", [
    (["--strategy", "servo", "--servo", "kp=fast"], "error: --servo: kp='fast' is not a number"),
    (["--law", "p"], "error: --law: --law: only with --strategy servo"),
    (["--strategy", "servo", "--engage", "auto"], "error: --engage:"),
])
def test_cli_refuses_bad_strategy_options_before_flying(args, words):
    result = CliRunner().invoke(app, ["land", "--sim", *args])
    assert result.exit_code == 2 and words in result.output, result.output
    assert "Traceback" not in result.output and "connected" not in result.output
