"""Each fault in flight has a safe, tested behaviour (docs/land.md, the safety table)."""


from vlcli.land.camera_faults import CameraFaults

OFFSET = {"seed": 2, "pad.north_m": 0.8, "pad.east_m": 0.5}


def _kinds(sink, kind):
    return [e for e in sink.events if e.kind == kind]


def test_link_drop_mid_descent_autopilot_lands_and_vl_resumes(fly):
    summary, sink = fly({**OFFSET, "faults.dropout_at_s": 12.0, "faults.dropout_s": 3.0})
    reasons = [e.reason for e in sink.events]
    assert any(r.startswith("link lost") for r in reasons)
    assert any(r.startswith("link regained") for r in reasons)
    assert summary["landed"] and summary["touchdown_error_m"] < 0.15


def test_target_lost_at_3_m_climbs_holds_and_retries(fly):
    summary, sink = fly(OFFSET, camera_faults=CameraFaults(target_lost_at_m=3.0,
                                                           target_lost_s=4.0))
    holds = [e for e in sink.events if e.state == "hold"]
    assert holds and "target lost" in holds[0].reason and "climb 1.0 m" in holds[0].reason
    assert any("re-acquired" in e.reason for e in sink.events)
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


def test_target_lost_at_0_3_m_lands_straight_down(fly):
    summary, sink = fly(OFFSET, camera_faults=CameraFaults(target_lost_at_m=0.3,
                                                           target_lost_s=30.0))
    assert not [e for e in sink.events if e.state == "hold"]
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


def test_pilot_mode_change_ends_control_and_nothing_more_is_sent(fly):
    summary, sink = fly({**OFFSET, "faults.mode_change_at_s": 12.0,
                         "faults.mode_change_to": "LOITER"})
    aborts = _kinds(sink, "abort")
    assert aborts and aborts[-1].state == "released" and "LOITER" in aborts[-1].reason
    assert summary["mode"] == "LOITER" and not summary["landed"]
    # every target vl sent reached the vehicle, and none went out after the release
    assert summary["landing_targets_received"] == summary["targets_sent"]
    gcs_modes = [e for e in summary["sim_events"] if "(GCS)" in e["event"] and e["t_s"] > 12.0]
    assert gcs_modes == []


def test_garbage_bytes_on_the_link(fly):
    summary, _ = fly({**OFFSET, "faults.garbage_hz": 20.0})
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


def test_packet_loss(fly):
    summary, _ = fly({**OFFSET, "faults.packet_loss": 0.05})
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


def test_link_latency(fly):
    summary, _ = fly({**OFFSET, "faults.latency_s": 0.1})
    assert summary["landed"] and summary["touchdown_error_m"] < 0.15


def test_camera_freeze_mid_descent_holds_then_lands(fly):
    summary, sink = fly(OFFSET, camera_faults=CameraFaults(freeze_at_s=12.0, freeze_s=3.0))
    holds = [e for e in sink.events if e.state == "hold"]
    assert holds and "camera stalled" in holds[0].reason
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1
