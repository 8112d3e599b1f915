"""The truth-fed baseline's target (vlcli.land.truth): the pad where the frame saw it, moving."""

from types import SimpleNamespace

import numpy as np
import pytest

from vlcli.frames import PadPlacement
from vlcli.land.servo import ServoController
from vlcli.land.truth import PAD_VELOCITY_SIGMA_MPS, TruthPipeline
from vlcli.types import Frame, TargetState

TEL = SimpleNamespace(attitude=SimpleNamespace(yaw_rad=0.0))


class Inner:
    camera = None


def test_the_target_is_the_pad_at_capture_relative_to_the_vehicle_position_and_velocity():
    truth = TruthPipeline(Inner(), PadPlacement(0.0, 0.0, 0.1, 0.0))
    frame = Frame(np.zeros((2, 2), np.uint8), 12.5, 3, truth={
        "p_ned_m": np.array([4.0, 1.0, -3.0]), "v_ned_mps": np.array([1.5, 0.2, 0.3]),
        "pad_ned_m": np.array([4.5, 0.5, 0.1]), "pad_v_ned_mps": np.array([2.0, 0.0, 0.0])})
    state = truth.process(frame).state
    assert state.t_s == 12.5 and state.valid
    assert state.position_ned_m == pytest.approx([0.5, -0.5, 3.1])
    assert state.velocity_ned_mps == pytest.approx([0.5, -0.2, -0.3])


def test_without_the_pad_in_the_frame_the_placement_stands_still():
    truth = TruthPipeline(Inner(), PadPlacement(1.0, 2.0, 0.1, 0.0))
    frame = Frame(np.zeros((2, 2), np.uint8), 1.0, 0, truth={
        "p_ned_m": np.array([0.0, 0.0, -2.0]), "v_ned_mps": np.array([0.4, 0.0, 0.0])})
    state = truth.process(frame).state
    assert state.position_ned_m == pytest.approx([1.0, 2.0, 2.1])
    assert state.velocity_ned_mps == pytest.approx([-0.4, 0.0, 0.0])


def test_the_pads_own_velocity_is_known_to_servo_as_the_kf_filter_gives_it():
    truth = TruthPipeline(Inner(), PadPlacement(0.0, 0.0, 0.1, 0.0))
    frame = Frame(np.zeros((2, 2), np.uint8), 12.5, 3, truth={
        "p_ned_m": np.array([4.0, 1.0, -3.0]), "v_ned_mps": np.array([1.5, 0.2, 0.3]),
        "pad_ned_m": np.array([4.5, 0.5, 0.1]), "pad_v_ned_mps": np.array([2.0, -1.0, 0.2])})
    state = truth.process(frame).state
    assert state.pad_velocity_ned_mps == pytest.approx([2.0, -1.0, 0.2])
    assert np.all(state.pad_velocity_sigma_mps == PAD_VELOCITY_SIGMA_MPS)
    # sure enough for servo's feed-forward: over the pad's centre it flies the pad's velocity
    centred = TargetState(state.t_s, np.array([0.0, 0.0, 3.0]), state.velocity_ned_mps,
                          state.covariance, None, 0.0, True, "truth",
                          pad_velocity_ned_mps=state.pad_velocity_ned_mps,
                          pad_velocity_sigma_mps=state.pad_velocity_sigma_mps)
    cmd = ServoController({"law": "p", "gear_height_m": 0.0}).step(centred, TEL)
    assert cmd.velocity_ned_mps[:2] == pytest.approx([2.0, -1.0], abs=0.05)


def test_a_still_pads_own_velocity_is_zero():
    truth = TruthPipeline(Inner(), PadPlacement(1.0, 2.0, 0.1, 0.0))
    frame = Frame(np.zeros((2, 2), np.uint8), 1.0, 0, truth={
        "p_ned_m": np.array([0.0, 0.0, -2.0]), "v_ned_mps": np.array([0.4, 0.0, 0.0])})
    state = truth.process(frame).state
    assert state.pad_velocity_ned_mps == pytest.approx([0.0, 0.0, 0.0])


def test_servo_truth_fed_lands_on_a_still_pad_in_wind(fly):
    """A still pad's truth-fed rate is minus the vehicle's velocity and its own velocity 0:
    servo damps on the first and feeds forward nothing, and lands as on the camera."""
    summary, _ = fly({"seed": 2, "wind.speed_mps": 3.0, "pad.north_m": 0.6}, truth_fed=True,
                     strategy="servo", start_height_m=3.0)
    assert summary["landed"] is True and summary["on_pad"] is True
    assert summary["touchdown_error_m"] < 0.05
