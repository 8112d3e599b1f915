"""`vl sim --autopilot px4`: PX4's heartbeat, modes, parameters, streams, arming, OFFBOARD and
LANDING_TARGET handling, and AUTO.PRECLAND's phases, flown faster than real time."""

import math
import struct

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from support.sim_client import horizontal_m
from vlcli.frames import LOCATION_SCALING_FACTOR_M, Origin, global_to_ned
from vlcli.mavlink.modes import PX4_LOITER, PX4_OFFBOARD, PX4_PRECLAND, PX4_TAKEOFF

PX4 = {"vehicle.autopilot": "px4", "vehicle.ekf_ready_s": 1.0}
REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED


@pytest.fixture
def drive(drivers):
    return lambda overrides=None: drivers({**PX4, **(overrides or {})})


def test_heartbeat_and_parameters_are_px4s(drive):
    d = drive()
    d.pump(1.0)
    assert d.heartbeat.autopilot == mav.MAV_AUTOPILOT_PX4 and d.heartbeat.custom_mode == 0x10000
    got = {}
    for name in ("PLD_HACC_RAD", "PLD_BTOUT", "PLD_SRCH_ALT", "PLD_MAX_SRCH", "MPC_LAND_SPEED",
                 "EKF2_EV_CTRL"):
        d.m.mav.param_request_read_send(1, 1, name.encode(), -1)
        d.pump(0.1)
        msg = d.last["PARAM_VALUE"]
        assert msg.param_id == name
        got[name] = msg.param_value if msg.param_type == mav.MAV_PARAM_TYPE_REAL32 else \
            struct.unpack("<i", struct.pack("<f", msg.param_value))[0]  # PX4: ints bytewise
    assert got == {"PLD_HACC_RAD": pytest.approx(0.2), "PLD_BTOUT": 5.0, "PLD_SRCH_ALT": 10.0,
                   "PLD_MAX_SRCH": 3, "MPC_LAND_SPEED": pytest.approx(0.7), "EKF2_EV_CTRL": 0}
    # DO_SET_MODE(1, main, sub) and the heartbeat's main << 16 | sub << 24
    assert d.set_mode(4, 3) == 0
    d.pump(1.1)
    assert d.heartbeat.custom_mode == PX4_LOITER == 0x03040000


def test_streams_before_any_request(drive):
    """PX4's onboard link (mavlink_main.cpp, MAVLINK_MODE_ONBOARD) at its rates, the position
    messages once the estimator has one (from 1 s here)."""
    d = drive()
    d.pump(4.0)
    for kind, hz, seconds in (("ATTITUDE", 100, 4.0), ("SYS_STATUS", 5, 4.0),
                              ("EXTENDED_SYS_STATE", 5, 4.0), ("GPS_RAW_INT", 10, 4.0),
                              ("LOCAL_POSITION_NED", 30, 3.0), ("ODOMETRY", 30, 3.0),
                              ("GLOBAL_POSITION_INT", 50, 3.0), ("ALTITUDE", 10, 3.0),
                              ("ESTIMATOR_STATUS", 1, 4.0), ("HOME_POSITION", 0.5, 3.0)):
        assert d.counts.get(kind, 0) == pytest.approx(hz * seconds, abs=2), kind
    assert "SIM_STATE" not in d.counts and "VFR_HUD" not in d.counts


def test_arming_refused_while_the_estimator_settles(drive):
    d = drive({"vehicle.ekf_ready_s": None})  # PX4's default: about 35 s
    d.pump(5.0)
    assert d.arm() == REJECTED
    assert "Arming denied: Resolve system health failures first" in d.texts
    d.pump(31.0)
    assert d.arm() == mav.MAV_RESULT_ACCEPTED and "Armed by external command" in d.texts


def test_offboard_needs_the_setpoint_stream_first_and_leaves_when_it_stops(drive):
    d = drive()
    d.pump(3.5)
    assert d.set_mode(6) == REJECTED
    assert "Switching to Offboard is currently not available" in d.texts
    here = d.vehicle.nav.p_ned_m

    def setpoint():
        d.m.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED,
                                                   0b110111111000, here[0], here[1], -3.0,
                                                   0, 0, 0, 0, 0, 0, 0, 0)
    d.pump(1.0, each=d.every(0.1, setpoint))
    assert d.set_mode(6) == mav.MAV_RESULT_ACCEPTED
    assert d.arm() == mav.MAV_RESULT_ACCEPTED
    d.pump(8.0, each=d.every(0.1, setpoint))
    assert d.vehicle.custom_mode == PX4_OFFBOARD
    assert d.true_ned_m()[2] == pytest.approx(-3.0, abs=0.3)  # flew the setpoint
    d.pump(2.0)  # the stream stops: COM_OF_LOSS_T 1 s, then Hold
    assert d.vehicle.custom_mode == PX4_LOITER
    assert "Failsafe activated: offboard signal lost" in d.texts


def test_landing_target_only_in_local_ned_with_a_position(drive):
    d = drive()
    d.pump(3.5)
    d.m.mav.landing_target_send(0, 0, mav.MAV_FRAME_BODY_FRD, 0, 0, 5.0, 0, 0, 0.1, 0.2, 5.0,
                                [1, 0, 0, 0], 2, 1)
    d.pump(0.1)
    assert "landing target: coordinate frame 12 unsupported" in d.texts
    assert d.vehicle.landing_targets == 0 and d.vehicle.landing_targets_rejected == 1
    d.send_target_local_ned((1.0, 2.0, 0.1))
    d.pump(0.1)
    assert d.vehicle.landing_targets == 1
    assert list(d.vehicle.precland_px4.target.ned_m) == pytest.approx([1.0, 2.0, 0.1])
    # position_valid 0: an IR-LOCK report, which needs the distance sensor (none here)
    d.m.mav.landing_target_send(0, 0, mav.MAV_FRAME_BODY_FRD, 0.1, 0.0, 0, 0, 0, 0, 0, 0,
                                [1, 0, 0, 0], 2, 0)
    d.pump(0.1)
    assert d.vehicle.landing_targets == 1 and d.vehicle.landing_targets_rejected == 2


def take_off(d, height_m):
    d.pump(3.5)
    home_amsl = d.server.scenario.origin.alt_m
    assert d.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                     home_amsl + height_m) == 0
    assert d.arm() == 0
    assert d.pump(30.0, until=lambda: d.vehicle.custom_mode == PX4_LOITER)
    d.pump(3.0)
    assert -d.true_ned_m()[2] == pytest.approx(height_m, abs=0.3)


def test_precland_approaches_then_descends_and_a_short_loss_goes_unnoticed(drive):
    d = drive({"start.north_m": -3.0})
    take_off(d, 6.0)
    pad = d.pad_ned_m()
    track = []
    sending = {"on": True}

    def stream():
        if sending["on"]:
            d.send_target_local_ned(pad)  # GPS: the local frame is the world's
    each = d.every(1 / 30, stream)

    def record():
        each()
        track.append((d.t_s, d.true_ned_m(), d.vehicle.precland_px4.state))
    d.pump(0.5, each=record)
    assert d.set_mode(4, 9) == 0 and d.vehicle.custom_mode == PX4_PRECLAND
    t0 = d.t_s
    assert d.pump(20.0, each=record, until=lambda: track[-1][1][2] > -4.5)
    # flew to the target at its height first, then descended
    t = np.array([r[0] for r in track])
    p = np.array([r[1] for r in track])
    near = np.flatnonzero((np.abs(p[:, 0] - pad[0]) < 0.2) & (np.abs(p[:, 1] - pad[1]) < 0.2)
                          & (t > t0))
    descending = np.flatnonzero((p[:, 2] > -6.0 + 0.15) & (t > t0))
    assert near.size and descending.size
    assert t[descending[0]] - t[near[0]] >= 2.0  # within PLD_HACC_RAD for 2 s first
    assert np.all(np.abs(p[(t > t0) & (t < t[near[0]]), 2] + 6.0) < 0.3)  # at its height
    # a 3 s gap (< PLD_BTOUT): not noticed, it keeps descending on the last position
    sending["on"] = False
    z_before = d.true_ned_m()[2]
    d.pump(3.0, each=record)
    assert d.true_ned_m()[2] > z_before + 1.0
    assert not any("Lost landing target" in text for text in d.texts)
    sending["on"] = True
    assert d.pump(30.0, each=record, until=lambda: not d.vehicle.armed)
    [touchdown] = d.vehicle.body.touchdowns
    assert horizontal_m(touchdown["p_ned_m"], pad) < 0.1
    texts = d.texts
    assert texts.index("Landing detected") < texts.index("Disarmed by landing")


def test_precland_long_loss_searches_then_lands_plainly(drive):
    d = drive({"start.north_m": -3.0})
    take_off(d, 6.0)
    pad = d.pad_ned_m()
    sending = {"on": True}
    each = d.every(1 / 30, lambda: sending["on"] and d.send_target_local_ned(pad))
    assert d.set_mode(4, 9) == 0
    assert d.pump(20.0, each=each, until=lambda: d.true_ned_m()[2] > -4.0)
    sending["on"] = False  # lost for good (> PLD_BTOUT)
    heights = []
    assert d.pump(60.0, each=lambda: heights.append(-d.true_ned_m()[2]),
                  until=lambda: not d.vehicle.armed)
    texts = d.texts
    lost = texts.index("Lost landing target while landing (descending).")
    assert lost < texts.index("Climbing to search altitude.") < texts.index("Search timed out")
    assert texts.index("Search timed out") < texts.index("Falling back to normal land.") < \
        texts.index("Disarmed by landing")
    assert max(heights) == pytest.approx(10.0, abs=0.5)  # PLD_SRCH_ALT
    states = [s for _, s in d.vehicle.precland_px4.history]
    assert states[-5:] == ["horizontal approach", "descend above target", "start", "search",
                           "fallback"]


def test_an_irlock_report_is_scaled_by_the_distance_sensor():
    from vlcli.sim.px4 import Px4Vehicle
    from vlcli.sim.vehicle import Params

    v = Px4Vehicle(params=Params(ekf_ready_s=0.0))
    v.state.p_ned_m = np.array([1.0, 2.0, -4.0])
    v.nav = v.nav_estimate.update(v.state, 0.0)
    v.rangefinder_m = 4.0  # level: 4 m to the ground
    # image right (angle_x) is body right, image down (angle_y) is body back: heading north
    assert v.landing_target(mav.MAV_FRAME_BODY_FRD, False, 0, 0, 0, 0.1, -0.05, 0)
    assert list(v.precland_px4.target.ned_m) == pytest.approx([1.0 + 0.2, 2.0 + 0.4, 0.0])
    v.rangefinder_m = None  # no distance sensor: no estimate
    assert not v.landing_target(mav.MAV_FRAME_BODY_FRD, False, 0, 0, 0, 0.1, -0.05, 0)


def takeoff_cmd(d, alt_amsl_m=math.nan, lat_deg=math.nan, lon_deg=math.nan):
    return d.command(mav.MAV_CMD_NAV_TAKEOFF, math.nan, math.nan, math.nan, math.nan, lat_deg,
                     lon_deg, alt_amsl_m)


def test_takeoff_waits_for_arming_then_climbs_mis_takeoff_alt_without_an_altitude(drive):
    """Commander switches to AUTO.TAKEOFF at once; Navigator takes off only once armed, to
    MIS_TAKEOFF_ALT above where it is when param7 is NaN (MAVSDK's takeoff)."""
    d = drive()
    d.pump(3.5)
    assert takeoff_cmd(d) == mav.MAV_RESULT_ACCEPTED
    assert d.vehicle.custom_mode == PX4_TAKEOFF
    d.pump(3.0)
    assert d.true_ned_m()[2] == 0.0 and not d.vehicle.armed  # nothing while disarmed
    # MAVSDK's arm: every unused parameter NaN
    assert d.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, *[math.nan] * 6) == 0
    assert d.pump(20.0, until=lambda: d.vehicle.custom_mode == PX4_LOITER)
    assert "Using default takeoff altitude: 2.5 m" in d.texts
    d.pump(3.0)
    assert -d.true_ned_m()[2] == pytest.approx(2.5, abs=0.15)  # holds at the takeoff point


def test_takeoff_below_the_vehicle_does_not_climb_and_preflight_disarm_follows(drive):
    """An AMSL altitude at or below the vehicle's (a height above home sent as if it were
    AMSL): "Already higher than takeoff altitude", the takeoff is done on the ground, Hold, and
    COM_DISARM_PRFLT (10 s) later "Disarmed by auto preflight disarming" (what real PX4 did
    with vl land before)."""
    d = drive()
    d.pump(3.5)
    assert d.arm() == 0
    t_armed = d.t_s
    assert takeoff_cmd(d, alt_amsl_m=5.0) == 0  # origin at 584 m AMSL
    assert "Already higher than takeoff altitude" in d.texts
    assert d.pump(12.0, until=lambda: not d.vehicle.armed)
    assert d.t_s - t_armed == pytest.approx(10.0, abs=0.1)
    assert d.vehicle.custom_mode == PX4_LOITER and d.true_ned_m()[2] == 0.0
    assert d.texts[-1] == "Disarmed by auto preflight disarming"


def test_takeoff_flies_to_a_given_latitude_longitude(drive):
    """param5/param6 both finite: the takeoff's target lies there (vl's own takeoff sends NaN:
    0, 0 would be the Gulf of Guinea)."""
    d = drive()
    d.pump(3.5)
    o = d.server.scenario.origin
    lat = o.lat_deg + 3.0 / LOCATION_SCALING_FACTOR_M * 1e-7  # 3 m north of the origin
    home_amsl = o.alt_m
    assert d.arm() == 0
    assert takeoff_cmd(d, home_amsl + 4.0, lat, o.lon_deg) == 0
    assert d.pump(20.0, until=lambda: d.vehicle.custom_mode == PX4_LOITER)
    d.pump(5.0)
    # COMMAND_LONG carries them as float32: about 0.5 m off at this latitude, as on PX4
    lat32, lon32 = np.float32(lat), np.float32(o.lon_deg)
    north, east, _ = global_to_ned(Origin(o.lat_deg, o.lon_deg, o.alt_m),
                                   round(float(lat32) * 1e7), round(float(lon32) * 1e7), 0.0)
    assert abs(east) > 0.3  # the float32 rounding shows
    assert list(d.true_ned_m()) == pytest.approx([north, east, -4.0], abs=0.2)
    # COMMAND_INT carries 1e-7 degrees: exactly 3 m north
    d.m.mav.command_int_send(1, 1, mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_NAV_TAKEOFF, 0, 0,
                             math.nan, math.nan, math.nan, math.nan, round(o.lat_deg * 1e7) + 270,
                             round(o.lon_deg * 1e7), home_amsl + 5.0)
    assert d.pump(20.0, until=lambda: d.vehicle.custom_mode == PX4_LOITER and
                  d.true_ned_m()[2] < -4.5)
    d.pump(5.0)
    assert list(d.true_ned_m()) == pytest.approx([270 * LOCATION_SCALING_FACTOR_M, 0.0, -5.0],
                                                 abs=0.15)


def test_a_new_takeoff_in_the_air_goes_to_its_altitude(drive):
    d = drive()
    take_off(d, 3.0)
    home_amsl = d.server.scenario.origin.alt_m
    assert takeoff_cmd(d, home_amsl + 6.0) == 0  # from Hold: AUTO.TAKEOFF again
    assert d.pump(20.0, until=lambda: d.vehicle.custom_mode == PX4_LOITER)
    d.pump(3.0)
    assert -d.true_ned_m()[2] == pytest.approx(6.0, abs=0.2)


def test_parameters_are_set_as_px4_takes_them(drive):
    """PARAM_SET: a float as REAL32, an integer bytewise as INT32, answered with PARAM_VALUE;
    the other type is refused unanswered, as PX4 does; MIS_TAKEOFF_ALT takes effect."""
    d = drive()
    d.pump(3.5)

    def param_set(name, value, kind):
        d.last.pop("PARAM_VALUE", None)
        d.m.mav.param_set_send(1, 1, name.encode(), value, kind)
        d.pump(0.1)
        return d.last.get("PARAM_VALUE")

    reply = param_set("MIS_TAKEOFF_ALT", 4.0, mav.MAV_PARAM_TYPE_REAL32)
    assert reply.param_id == "MIS_TAKEOFF_ALT" and reply.param_value == 4.0
    bytewise = struct.unpack("<f", struct.pack("<i", 2))[0]
    reply = param_set("PLD_MAX_SRCH", bytewise, mav.MAV_PARAM_TYPE_INT32)
    assert reply.param_type == mav.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", reply.param_value))[0] == 2
    assert d.vehicle.px4.pld_max_srch == 2
    assert param_set("MIS_TAKEOFF_ALT", 9.0, mav.MAV_PARAM_TYPE_INT32) is None  # wrong type
    assert param_set("NO_SUCH_PARAM", 1.0, mav.MAV_PARAM_TYPE_REAL32) is None
    assert d.server.params["MIS_TAKEOFF_ALT"] == 4.0
    assert takeoff_cmd(d) == 0 and d.arm() == 0
    assert d.pump(20.0, until=lambda: d.vehicle.custom_mode == PX4_LOITER)
    d.pump(3.0)
    assert -d.true_ned_m()[2] == pytest.approx(4.0, abs=0.15)


def test_every_command_is_acknowledged(drive):
    d = drive()
    d.pump(0.5)
    assert d.command(mav.MAV_CMD_DO_FENCE_ENABLE, 1) == mav.MAV_RESULT_UNSUPPORTED
    assert d.command(mav.MAV_CMD_NAV_LAND, *[math.nan] * 7) == REJECTED  # no position yet
    d.m.mav.ping_send(123, 7, 0, 0)
    d.pump(0.1)
    assert d.last["PING"].seq == 7 and d.last["PING"].target_system == 255


@pytest.mark.parametrize("ltest_mode", [0, 1])
def test_ltest_mode_stationary_makes_ekf2_fly_on_the_velocity_relative_to_a_moving_pad(
        ltest_mode):
    """LTEST_MODE 1: EKF2 fuses the IR-LOCK target's relative velocity as the vehicle's own
    (right only for a still pad); 0 (moving, PX4's default): it does not."""
    from vlcli.sim.pad_motion import PadGround, PadMotion
    from vlcli.sim.px4 import Px4Params, Px4Vehicle
    from vlcli.sim.vehicle import Params

    truck = PadMotion(0.0, 0.0, 0.1, kind="straight", speed_mps=2.0, accel_mps2=0.0,
                      course_deg=90.0)
    v = Px4Vehicle(params=Params(ekf_ready_s=0.0), px4=Px4Params(ltest_mode=ltest_mode),
                   ground=PadGround(truck, 0.1, (-0.7, -0.7, 0.7, 0.7)))
    v.state.p_ned_m = np.array([0.0, 0.0, -4.0])
    v.state.on_ground = False
    v.rangefinder_m = 4.0
    v.step()
    assert v.landing_target(mav.MAV_FRAME_BODY_FRD, False, 0, 0, 0, 0.0, 0.0, 0)
    v.step()
    east = v.nav.v_ned_mps[1] - v.state.v_ned_mps[1]
    assert east == pytest.approx(-2.0 if ltest_mode == 1 else 0.0, abs=0.1)
    for _ in range(120):  # 0.6 s without a report: EKF2 stops fusing it
        v.step()
    assert v.nav.v_ned_mps[1] - v.state.v_ned_mps[1] == pytest.approx(0.0, abs=0.1)
