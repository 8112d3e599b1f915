"""Camera source `sim`: frames rendered from SIM_STATE, checked through `vl locate`'s pipeline."""

import math
import socket
import time
from collections import deque

import cv2
import numpy as np
import pytest

from vlcli import plugins
from vlcli.camera.file import load_camera
from vlcli.geometry import matrix_from_rpy
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.link import Link
from vlcli.pad.resolve import resolve_pad
from vlcli.sim.camera_source import BodyCamera, SimCamera, TruePose, true_pose
from vlcli.frames import Origin, PadPlacement, ned_to_global, quaternion_from_R

mav = mavlink()


def hover_over(link, north_m, east_m, height_m):
    link.request_streams()
    assert link.set_mode("GUIDED") == 0
    assert link.wait_for(lambda t: t.local_position is not None, 10)
    assert link.arm() == 0 and link.takeoff(height_m) == 0
    link.send_position_ned(north_m, east_m, -height_m)
    assert link.wait_for(lambda t: abs(t.local_position.x_m - north_m) < 0.02 and
                         abs(t.local_position.y_m - east_m) < 0.02 and
                         abs(t.local_position.z_m + height_m) < 0.03, 20)


def record_states(vehicle):
    """The vehicle's true (t, p, R) at every physics step from now on."""
    states = deque(maxlen=20000)
    step = vehicle.step

    def recorded():
        step()
        states.append((round(vehicle.t_s, 6), vehicle.state.p_ned_m.copy(),
                       vehicle.state.R_ned_body.copy()))
    vehicle.step = recorded
    return states


def rotation_deg(R1, R2):
    return math.degrees(np.linalg.norm(cv2.Rodrigues(R1.T @ R2)[0]))


def test_frames_through_the_locate_pipeline_give_the_true_pose(start_sim):
    pad_ne = (1.0, -0.5)
    server = start_sim({"pad.north_m": pad_ne[0], "pad.east_m": pad_ne[1], "pad.yaw_deg": 25.0,
                        "wind.speed_mps": 2.0, "wind.gust_mps": 0.5}, speedup=4.0)
    history = record_states(server.vehicle)
    with Link.open(server.endpoints[0].address) as link:
        hover_over(link, pad_ne[0] + 0.05, pad_ne[1] - 0.03, 0.9)
        registry = plugins.registry()
        camera = load_camera("seed-002")
        cam = registry.get("camera_sources", "sim").factory("sim", camera, link=link,
                                                             scenario=server.scenario)
        pad = resolve_pad("aruco-8")
        detector = registry.get("detectors", "aruco").factory(pad, camera)
        estimator = registry.get("estimators", "joint").factory(pad, camera)
        try:
            for _ in range(3):
                frame = next(cam)
                truth = frame.truth
                # the truth is the vehicle's own state at the capture time
                [(p, R)] = [(p, R) for t, p, R in list(history)
                            if abs(t - frame.t_capture_s) < 1e-6]
                assert np.abs(truth["p_ned_m"][:2] - p[:2]).max() < 0.006  # 1e-7 deg lat/lon
                assert truth["p_ned_m"][2] == pytest.approx(p[2], abs=1e-4)
                assert truth["R_ned_body"] == pytest.approx(R, abs=1e-6)
                assert truth["t_pad_cam_m"][2] == pytest.approx(1.0, abs=0.05)
                detections = detector.detect(frame.image)
                for d in detections:  # the exact corners the render put there
                    assert np.abs(d.corners_px - truth["markers"][d.marker_id]).max() < 0.5
                est = estimator.estimate(detections)
                assert est is not None and len(est.marker_ids) >= 4
                # vl locate's target hovering at 1 m is 3 mm RMSE
                assert np.linalg.norm(est.t_pad_cam_m - truth["t_pad_cam_m"]) < 0.003
                assert rotation_deg(est.R_pad_cam, truth["R_pad_cam"]) < 0.1
        finally:
            cam.close()


def test_frames_come_at_the_camera_rate_after_its_latency(start_sim):
    server = start_sim({"camera.width_px": 320, "camera.height_px": 180, "camera.rate_hz": 10,
                        "camera.latency_s": 0.2, "camera.oversample": 1}, speedup=2.0)
    with Link.open(server.endpoints[0].address) as link:
        cam = plugins.registry().get("camera_sources", "sim").factory(
            "sim", None, link=link, scenario=server.scenario)
        try:
            frames = []
            for _ in range(5):
                frames.append(next(cam))
                assert link.telemetry().vehicle_time_s >= frames[-1].t_capture_s + 0.2 - 1e-6
        finally:
            cam.close()
    assert [f.index for f in frames] == list(range(5))
    assert frames[0].image.shape == (180, 320) and frames[0].image.dtype == np.uint8
    steps = np.diff([f.t_capture_s for f in frames]) / 0.1
    assert np.all(steps >= 0.79) and np.allclose(steps, np.round(steps), atol=0.21)  # the grid


def test_motion_blur_comes_from_the_motion():
    camera = load_camera("seed-002").scaled(320, 180)
    pad = resolve_pad("aruco-8")
    placement = PadPlacement(0.0, 0.0, 0.1, 0.0)
    sharp, blurred = (BodyCamera(camera, pad, placement, exposure_s=e) for e in (0.0, 0.03))
    still = TruePose(0.0, np.array([0.0, 0.0, -1.4]), np.eye(3), np.zeros(3), np.zeros(3))
    moving = TruePose(0.0, still.p_ned_m, np.eye(3), np.array([0.0, 4.0, 0.0]),
                      np.array([0.0, 0.0, 1.0]))

    def sharpness(img):
        return float(np.mean(np.abs(cv2.Laplacian(img.astype(np.float32), cv2.CV_32F))))

    assert np.array_equal(sharp.render(still)[0], blurred.render(still)[0])
    assert np.array_equal(sharp.render(moving)[0], sharp.render(still)[0])
    assert sharpness(blurred.render(moving)[0]) < 0.8 * sharpness(sharp.render(still)[0])
    # the blur is centred on the capture instant
    assert blurred.render(moving)[1].pose.t_pad_cam_m == pytest.approx(
        sharp.render(moving)[1].pose.t_pad_cam_m)


def test_a_camera_that_does_not_draw_still_tells_the_exact_truth():
    camera = load_camera("seed-002").scaled(320, 180)
    pad = resolve_pad("aruco-8")
    placement = PadPlacement(0.3, -0.2, 0.1, 20.0)
    pose = TruePose(0.0, np.array([0.1, 0.0, -1.6]), matrix_from_rpy(0.05, -0.08, 0.4),
                    np.array([0.5, 0.0, 0.0]), np.zeros(3))
    drawn_image, drawn = BodyCamera(camera, pad, placement, exposure_s=0.02).render(pose)
    blank_image, told = BodyCamera(camera, pad, placement, exposure_s=0.02,
                                   draw=False).render(pose)
    assert drawn_image.std() > 10 and blank_image.shape == drawn_image.shape
    assert not blank_image.any()
    assert told.marker_ids == drawn.marker_ids and len(told.markers) >= 4
    for a, b in zip(told.markers, drawn.markers):
        np.testing.assert_array_equal(a.corners_px, b.corners_px)
    np.testing.assert_array_equal(told.pose.t_pad_cam_m, drawn.pose.t_pad_cam_m)


def test_sim_state_as_arducopter_sitl_sends_it():
    origin = Origin()
    R = matrix_from_rpy(0.1, -0.05, 1.2)
    lat, lon, alt = ned_to_global(origin, (3.0, -4.0, -2.5))
    args = [*quaternion_from_R(R), 0, 0, 0, 0, 0, -9.8, 0.1, 0.2, 0.3, lat * 1e-7, lon * 1e-7,
            alt, 0, 0, 1.0, 2.0, -0.5]
    with_ints = true_pose(mav.MAVLink_sim_state_message(*args, lat, lon), origin, 7.0)
    floats_only = true_pose(mav.MAVLink_sim_state_message(*args, 0, 0), origin, 7.0)
    for pose in (with_ints, floats_only):
        assert pose.p_ned_m == pytest.approx([3.0, -4.0, -2.5], abs=0.006)
        assert pose.R_ned_body == pytest.approx(R, abs=1e-12)
        assert pose.v_ned_mps == pytest.approx([1.0, 2.0, -0.5])
        assert pose.omega_body_radps == pytest.approx([0.1, 0.2, 0.3])
        assert pose.time_boot_s == 7.0


def test_the_plugin_opens_its_own_link_to_a_second_endpoint(start_sim):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = start_sim({"camera.width_px": 160, "camera.height_px": 90,
                        "camera.oversample": 1}, speedup=2.0,
                       endpoints=("tcpin:127.0.0.1:0", f"udpin:127.0.0.1:{port}"))
    cam = plugins.registry().get("camera_sources", "sim").factory(
        f"udpout:127.0.0.1:{port}", None, scenario=server.scenario)
    assert isinstance(cam, SimCamera) and cam.owns_link
    try:
        frame = next(cam)
        assert frame.image.shape == (90, 160)
        assert frame.truth["t_pad_cam_m"][2] == pytest.approx(0.1, abs=1e-3)  # on the ground
    finally:
        cam.close()
    time.sleep(0.05)
    assert cam.link._stop.is_set()


def test_a_simulator_that_sends_no_state_is_named_as_the_reason(start_sim, monkeypatch):
    from vlcli.errors import VlError
    from vlcli.sim.sensors import STREAMABLE

    monkeypatch.setitem(STREAMABLE, "SIM_STATE", lambda sensors: None)
    server = start_sim({"camera.width_px": 160, "camera.height_px": 90})
    with Link.open(server.endpoints[0].address) as link:
        cam = plugins.registry().get("camera_sources", "sim").factory(
            None, None, link=link, scenario=server.scenario, timeout_s=1.0)
        with pytest.raises(VlError) as err:
            next(cam)
        cam.close()
    assert str(err.value) == (f"sim camera: no SIM_STATE, HIL_STATE_QUATERNION, ODOMETRY or "
                              f"LOCAL_POSITION_NED from {link.spec}: the simulator sends no "
                              "state to render from")


def test_real_world_renders_the_pad_as_built_and_tells_the_pipeline_the_files():
    from vlcli.sim.camera_source import real_world
    from vlcli.sim.scenario import load_scenario
    from vlcli.synth.as_built import build
    from vlcli.synth.calibration_error import calibration_of

    scenario = load_scenario(None, {"seed": 9, "real_world.enabled": True,
                                    "real_world.pad_curl_mm": 0.0, "pad.yaw_deg": 30.0})
    camera = load_camera("seed-002").scaled(320, 180)
    pad = resolve_pad("aruco-8")
    world = real_world(scenario, camera, pad)
    assert world["camera_file"] == calibration_of(camera, 9)
    assert [m.center_m for m in world["pad_file"].markers] == [m.center_m for m in pad.markers]
    assert world["pad_file"].tolerance_m > 0.0003  # make-pad's, from the A4 tiling
    built = build(pad, seed=9)
    assert [m.center_m for m in world["pad"].markers] == [m.center_m for m in built.pad.markers]
    # The sun's compass bearing in the pad frame: the pad's top edge faces 30 degrees.
    assert world["effects"]["sun_azimuth_deg"] == pytest.approx(90.0 - (200.0 - 30.0))
    effects = world.pop("effects")
    assert effects["rolling_shutter_s"] == pytest.approx(0.025)
    view = BodyCamera(camera, world.pop("pad"), PadPlacement(0.0, 0.0, 0.1, 30.0), **world)
    assert view.camera_file != view.camera and view.pad_file is world["pad_file"]
    still = TruePose(0.0, np.array([0.0, 0.0, -1.4]), np.eye(3), np.zeros(3), np.zeros(3))
    _, truth = view.render(still)
    for m in truth.markers:  # the truth is the pad as built, not the file
        true = next(t for t in built.pad.markers if t.id == m.marker.id)
        assert m.marker.center_m == true.center_m


def test_auto_exposure_steps_from_frame_to_frame():
    from vlcli.synth.effects import AutoExposure, Effects

    camera = load_camera("seed-002").scaled(320, 180)
    view = BodyCamera(camera, resolve_pad("aruco-8"), PadPlacement(0.0, 0.0, 0.1, 0.0),
                      effects=Effects.none().with_(background=20.0),
                      auto_exposure=AutoExposure(target_level=110.0))
    low = TruePose(0.0, np.array([0.0, 0.0, -0.5]), np.eye(3), np.zeros(3), np.zeros(3))
    first, _ = view.render(low)
    assert view.auto_exposure.exposure == pytest.approx(2 ** (-1 / 3))  # mostly white pad
    second, _ = view.render(low)
    ratio = second.astype(float)[first > 30] / first.astype(float)[first > 30]
    assert np.median(ratio) == pytest.approx(2 ** (-1 / 3), abs=0.02)


def test_the_rolling_shutter_follows_the_vehicles_motion():
    from vlcli.synth.effects import Effects
    from vlcli.synth.world import project_scene

    camera = load_camera("seed-002").scaled(320, 180)
    pad = resolve_pad("aruco-8")
    placement = PadPlacement(0.0, 0.0, 0.1, 0.0)
    view = BodyCamera(camera, pad, placement,
                      effects=Effects.none().with_(rolling_shutter_s=0.03))
    moving = TruePose(0.0, np.array([0.0, 0.0, -1.2]), np.eye(3), np.array([2.0, 0.0, 0.0]),
                      np.array([0.0, 0.0, 0.5]))
    motion = view.motion_of(moving)
    # North is the pad's +y when the pad's top faces north; the body yaws at 0.5 rad/s,
    # the camera (looking down, image top forward) about its optical axis, +z.
    np.testing.assert_allclose(motion.v_pad_mps, [0.0, 2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(motion.omega_cam_radps, [0.0, 0.0, 0.5], atol=1e-6)
    _, truth = view.render(moving)
    _, still = BodyCamera(camera, pad, placement).render(moving)
    pose = view.pose_of(moving)
    for m, s in zip(truth.markers, still.markers):
        want = project_scene(m.marker.corners_pad_m()[:, :2], camera, pose, motion=motion,
                             readout_s=0.03)
        np.testing.assert_allclose(m.corners_px, want, atol=1e-9)
        assert np.abs(m.corners_px - s.corners_px).max() > 0.5


def test_a_real_world_scenario_renders_the_truth_and_tells_the_pipeline_the_files():
    from vlcli.sim.camera_source import sim_camera_from_scenario
    from vlcli.sim.scenario import load_scenario
    from vlcli.synth.as_built import build

    class StubLink:
        spec = "stub"

        def subscribe(self, *args, **kwargs):
            return None

        def request_message_interval(self, *args):
            pass

    ideal = sim_camera_from_scenario(StubLink(), load_scenario(None, {"seed": 4}))
    assert ideal.camera == ideal.view.camera and ideal.pad is ideal.view.pad
    real = sim_camera_from_scenario(StubLink(), load_scenario(
        None, {"seed": 4, "real_world.enabled": True}))
    assert real.camera != real.view.camera  # the pipeline gets the calibration
    assert real.camera.metadata["projection_sigma_px"] > 0
    assert real.pad.tolerance_m is not None  # and the pad file make-pad writes
    built = build(resolve_pad("aruco-8"), seed=4)
    assert [m.center_m for m in real.view.pad.markers] == [m.center_m for m in built.pad.markers]
    assert real.view.synth.surface is not None and real.view.auto_exposure is not None
    assert real.view.effects.rolling_shutter_s == pytest.approx(0.025)
    assert real.view.effects.shadow_depth == pytest.approx(0.6)


def test_the_camera_section_sets_noise_softness_and_exposure():
    from vlcli.sim.camera_source import scenario_effects
    from vlcli.sim.scenario import load_scenario
    from vlcli.synth.effects import Effects

    default = scenario_effects(load_scenario(None, {}))
    assert (default.noise_sigma, default.blur_sigma_px, default.exposure) == (
        Effects().noise_sigma, Effects().blur_sigma_px, 1.0)
    set_ = scenario_effects(load_scenario(None, {"camera.noise_sigma": 6.0,
                                                 "camera.blur_sigma_px": 1.5,
                                                 "camera.exposure_gain": 0.5}))
    assert (set_.noise_sigma, set_.blur_sigma_px, set_.exposure) == (6.0, 1.5, 0.5)
    # without the effects, a noise asked for is still there
    bare = scenario_effects(load_scenario(None, {"camera.effects": False,
                                                 "camera.noise_sigma": 4.0}))
    assert bare.noise_sigma == 4.0 and bare.blur_sigma_px == 0.0
