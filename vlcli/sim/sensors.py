"""What the simulated autopilot reports: MAVLink messages built from the vehicle's state,
with the scenario's sensor noise (its own seeded stream, so asking for more telemetry never
changes the flight) and the rangefinder's range limits. SIM_STATE carries the truth."""

from __future__ import annotations

import math
import time

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.geometry import rpy_from_matrix
from vlcli.mavlink.modes import GUIDED
from vlcli.sim.dynamics import E3, G_MPS2
from vlcli.frames import Origin, ned_to_global, quaternion_from_R
from vlcli.sim.scenario import Scenario
from vlcli.sim.vehicle import Vehicle

# SYS_STATUS as GCS_MAVLINK::update_sensor_status_flags fills it for SITL Copter.
_SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mav.MAV_SYS_STATUS_SENSOR_3D_MAG | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            | mav.MAV_SYS_STATUS_AHRS | mav.MAV_SYS_STATUS_SENSOR_BATTERY
            | mav.MAV_SYS_STATUS_LOGGING | mav.MAV_SYS_STATUS_PREARM_CHECK)
_CONTROL = (mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
_EKF_ATTITUDE_ONLY = mav.EKF_ATTITUDE | mav.EKF_VELOCITY_VERT | mav.EKF_POS_VERT_ABS
_EKF_ALL = (_EKF_ATTITUDE_ONLY | mav.EKF_VELOCITY_HORIZ | mav.EKF_POS_HORIZ_REL
            | mav.EKF_POS_HORIZ_ABS | mav.EKF_PRED_POS_HORIZ_REL | mav.EKF_PRED_POS_HORIZ_ABS)


class Sensors:
    def __init__(self, vehicle: Vehicle, scenario: Scenario, rng: np.random.Generator,
                 flavour=None):
        from vlcli.sim.flavour import flavour_for

        self.flavour = flavour if flavour is not None else flavour_for(scenario)
        self.v = vehicle
        self.sc = scenario
        self.rng = rng
        o = scenario.origin
        self.origin = Origin(o.lat_deg, o.lon_deg, o.alt_m)
        self._range_sample: tuple[float, int] | None = None  # (time, cm): the sensor's own rate

    def _noise(self, sigma: float, n: int = 3) -> np.ndarray:
        return self.rng.standard_normal(n) * sigma if sigma > 0 else np.zeros(n)

    @property
    def time_boot_ms(self) -> int:
        return int(round(self.v.t_s * 1000)) & 0xFFFFFFFF

    def heartbeat(self):
        v = self.v
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
        if v.mode == GUIDED:
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.flavour.is_px4 and (v.custom_mode >> 16) & 0xFF == 4:  # PX4's AUTO modes
            base |= mav.MAV_MODE_FLAG_AUTO_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if v.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        status = mav.MAV_STATE_ACTIVE if v.armed else mav.MAV_STATE_STANDBY
        return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, self.flavour.autopilot,
                                             base, v.custom_mode, status, 3)

    def sys_status(self):
        v = self.v
        present = _SENSORS | _CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        enabled = _SENSORS | _CONTROL
        if v.armed:
            enabled |= mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        # the geofence's health bit is set while it is not breached, present or not (FENCE_ENABLE 0)
        health = present | mav.MAV_SYS_STATUS_GEOFENCE
        if not v.position_ok:
            health &= ~(mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_AHRS)
        if v.prearm_failure() is not None:
            health &= ~mav.MAV_SYS_STATUS_PREARM_CHECK
        if self.flavour.is_px4:  # streams/SYS_STATUS.hpp sets only its health bit: can_arm
            present &= ~mav.MAV_SYS_STATUS_PREARM_CHECK
            enabled &= ~mav.MAV_SYS_STATUS_PREARM_CHECK
        if not self.sc.vehicle.gps:  # no GPS at all; the vision position instead
            present &= ~mav.MAV_SYS_STATUS_SENSOR_GPS
            enabled &= ~mav.MAV_SYS_STATUS_SENSOR_GPS
            health &= ~mav.MAV_SYS_STATUS_SENSOR_GPS
            bit = mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION
            present, enabled = present | bit, enabled | bit
            if v.position_ok:
                health |= bit
        if self.sc.rangefinder.enabled:
            bit = mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION
            present, enabled = present | bit, enabled | bit
            health |= bit
        return mav.MAVLink_sys_status_message(present, enabled, health, 150, 12400,
                                              1500 if v.armed else 100, 90, 0, 0, 0, 0, 0, 0)

    def attitude(self):
        s = self.v.state
        roll, pitch, yaw = np.array(rpy_from_matrix(s.R_ned_body)) + self._noise(
            math.radians(self.sc.noise.attitude_deg))
        w = s.omega_body_radps + self._noise(math.radians(self.sc.noise.gyro_dps))
        return mav.MAVLink_attitude_message(self.time_boot_ms, roll, pitch,
                                            math.remainder(yaw, 2 * math.pi), *w)

    def local_position_ned(self):
        """The EKF's estimate (:mod:`vlcli.sim.ekf`), as the autopilot reports it."""
        if not self.v.position_ok:
            return None
        s = self.v.nav
        return mav.MAVLink_local_position_ned_message(self.time_boot_ms, *s.p_ned_m, *s.v_ned_mps)

    def global_position_int(self):
        if not self.v.position_ok:
            return None
        s = self.v.nav
        lat, lon, alt = ned_to_global(self.origin, s.p_ned_m)
        rel = self.v.home_ned_m[2] - s.p_ned_m[2]
        hdg = int(round(math.degrees(s.yaw_rad) % 360 * 100)) % 36000
        vn, ve, vd = (int(round(x * 100)) for x in s.v_ned_mps)
        return mav.MAVLink_global_position_int_message(self.time_boot_ms, lat, lon,
                                                       int(round(alt * 1000)),
                                                       int(round(rel * 1000)), vn, ve, vd, hdg)

    def gps_raw_int(self):
        """The GPS receiver: a 3D fix with 10 satellites once the simulated EKF has started
        (MAVSDK wants fix_type >= 3 and 8 satellites where SYS_STATUS has no GPS bit), no fix
        before, NO_GPS without one (``--no-gps``). Its position is the truth."""
        v = self.v
        if not self.sc.vehicle.gps:
            return mav.MAVLink_gps_raw_int_message(int(v.t_s * 1e6), mav.GPS_FIX_TYPE_NO_GPS,
                                                   0, 0, 0, 65535, 65535, 65535, 65535, 0)
        fix = v.estimator_started
        s = v.state
        lat, lon, alt = ned_to_global(self.origin, s.p_ned_m)
        ground_cms = int(round(math.hypot(s.v_ned_mps[0], s.v_ned_mps[1]) * 100))
        cog = int(round(math.degrees(math.atan2(s.v_ned_mps[1], s.v_ned_mps[0])) % 360 * 100))
        return mav.MAVLink_gps_raw_int_message(
            int(v.t_s * 1e6), mav.GPS_FIX_TYPE_3D_FIX if fix else mav.GPS_FIX_TYPE_NO_FIX,
            lat if fix else 0, lon if fix else 0, int(round(alt * 1000)) if fix else 0,
            70 if fix else 65535, 120 if fix else 65535, ground_cms if fix else 65535,
            cog % 36000 if fix else 65535, 10 if fix else 0)

    def altitude(self):
        """ALTITUDE as PX4 fills it: AMSL, local (up from the local origin), above home."""
        if not self.v.position_ok:
            return None
        down = float(self.v.nav.p_ned_m[2])
        amsl = self.origin.alt_m - down
        rel = float(self.v.home_ned_m[2]) - down
        clearance = self.rangefinder_m()
        return mav.MAVLink_altitude_message(int(self.v.t_s * 1e6), amsl, amsl, -down, rel,
                                            math.nan, math.nan if clearance is None
                                            else clearance)

    def estimator_status(self):
        """PX4's ESTIMATOR_STATUS: the same solution flags as ArduPilot's EKF_STATUS_REPORT
        (the bit values agree) and test ratios well inside 1."""
        ok = self.v.position_ok
        ratio = 0.1 if ok else 1.0
        return mav.MAVLink_estimator_status_message(
            int(self.v.t_s * 1e6), _EKF_ALL if ok else _EKF_ATTITUDE_ONLY, ratio, ratio, ratio,
            ratio, 0.0, 0.0, 0.05 if ok else 1e3, 0.1 if ok else 1e3)

    def odometry(self):
        """The EKF's estimate as PX4 streams it: local NED pose, body-frame velocity."""
        if not self.v.position_ok:
            return None
        s = self.v.nav
        v_body = s.R_ned_body.T @ s.v_ned_mps
        var = self.v.nav_estimate.var_m2 if not self.v.nav_estimate.gps else np.full(3, 0.01)
        pose_cov = [math.nan] * 21
        pose_cov[0], pose_cov[6], pose_cov[11] = (float(x) for x in var)
        return mav.MAVLink_odometry_message(
            int(self.v.t_s * 1e6), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, *s.p_ned_m,
            list(quaternion_from_R(s.R_ned_body)), *v_body, *s.omega_body_radps, pose_cov,
            [math.nan] * 21, self.v.nav_estimate.resets & 0xFF, mav.MAV_ESTIMATOR_TYPE_NAIVE, 100)

    def extended_sys_state(self):
        return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED,
                                                      self.v.landed_state)

    def rangefinder_m(self) -> float | None:
        """The downward rangefinder's reading (metres), ``None`` out of range or disabled."""
        rf = self.sc.rangefinder
        if not rf.enabled:
            return None
        d = self._rangefinder_raw()
        return d if d is not None and rf.min_m <= d <= rf.max_m else None

    def rangefinder_height_m(self) -> float | None:
        """What Copter's rangefinder_state holds: the reading tilt-corrected into a height."""
        d = self.rangefinder_m()
        return None if d is None else d * float(self.v.state.R_ned_body[2, 2])

    def _rangefinder_raw(self) -> float | None:
        s = self.v.state
        down = float((s.R_ned_body @ E3)[2])  # cosine of the tilt
        if down < 0.1:
            return None  # looking at the horizon
        ground = self.v.body.ground
        rest_m = 0.0 if ground is None else ground.below(s.p_ned_m, self.v.t_s)[0]
        return (self.sc.vehicle.gear_height_m + rest_m - s.p_ned_m[2]) / down

    def distance_sensor(self):
        rf = self.sc.rangefinder
        if not rf.enabled:
            return None
        lo, hi = int(round(rf.min_m * 100)), int(round(rf.max_m * 100))
        last = self._range_sample
        if last is None or self.v.t_s - last[0] >= 1 / rf.rate_hz - 1e-9:
            d = self._rangefinder_raw()
            if d is None or d > rf.max_m:
                cm = hi + 1  # MAVLink: max_distance + 1 means nothing in range
            else:
                d = max(rf.min_m, d + float(self._noise(rf.noise_m, 1)[0]))
                cm = int(round(d * 100))
            self._range_sample = (self.v.t_s, cm)
        cm = self._range_sample[1]
        return mav.MAVLink_distance_sensor_message(
            self.time_boot_ms, lo, hi, min(cm, 65535), mav.MAV_DISTANCE_SENSOR_ULTRASOUND, 0,
            mav.MAV_SENSOR_ROTATION_PITCH_270, 255, 0, 0, [0.0] * 4, 0)

    def ekf_status_report(self):
        flags = _EKF_ALL if self.v.position_ok else _EKF_ATTITUDE_ONLY
        var = 0.05 if self.v.position_ok else 1.0
        return mav.MAVLink_ekf_status_report_message(flags, var, var, var, 0.05, 0.0, 0.0)

    def _home_global(self):
        return ned_to_global(self.origin, self.v.home_ned_m)

    def home_position(self):
        if not self.v.position_ok:
            return None
        lat, lon, alt = self._home_global()
        x, y, z = self.v.home_ned_m
        return mav.MAVLink_home_position_message(lat, lon, int(round(alt * 1000)), x, y, z,
                                                 [1.0, 0.0, 0.0, 0.0], 0, 0, 0,
                                                 int(self.v.t_s * 1e6))

    def gps_global_origin(self):
        # the scenario's origin, which SIM_STATE's lat/lon are relative to: sent without GPS
        # too, so that a client can place the truth (the sim camera does)
        if not self.v.estimator_started:
            return None
        o = self.origin
        return mav.MAVLink_gps_global_origin_message(int(round(o.lat_deg * 1e7)),
                                                     int(round(o.lon_deg * 1e7)),
                                                     int(round(o.alt_m * 1000)),
                                                     int(self.v.t_s * 1e6))

    def sim_state(self):
        """The truth, as ArduPilot's SITL reports it (SIM_STATE, common message 108); PX4
        sends none (its SIH: HIL_STATE_QUATERNION)."""
        if self.flavour.is_px4:
            return None
        s = self.v.state
        q = quaternion_from_R(s.R_ned_body)
        roll, pitch, yaw = rpy_from_matrix(s.R_ned_body)
        specific_force = s.R_ned_body.T @ (s.accel_ned_mps2 - G_MPS2 * E3)
        lat, lon, alt = ned_to_global(self.origin, s.p_ned_m)
        return mav.MAVLink_sim_state_message(
            *q, roll, pitch, yaw, *specific_force, *s.omega_body_radps, lat * 1e-7, lon * 1e-7,
            alt, 0.0, 0.0, *s.v_ned_mps, lat, lon)

    def hil_state_quaternion(self):
        """The truth as PX4's SIH sends it (HIL_STATE_QUATERNION from the groundtruth topics:
        boot time in us, degE7, AMSL mm, NED cm/s, body rates, specific force in mG), when
        asked (PX4 streams it unasked only on SIH's display link, UDP 19410); ArduPilot sends
        none."""
        if not self.flavour.is_px4:
            return None
        s = self.v.state
        lat, lon, alt = ned_to_global(self.origin, s.p_ned_m)
        mg = s.R_ned_body.T @ (s.accel_ned_mps2 - G_MPS2 * E3) / G_MPS2 * 1000.0
        air_cmps = int(min(65535, round(float(np.linalg.norm(s.v_ned_mps - self.v.wind_ned_mps))
                                        * 100)))
        vn, ve, vd = (int(round(float(x) * 100)) for x in s.v_ned_mps)
        ax, ay, az = (int(max(-32768, min(32767, round(float(x))))) for x in mg)
        return mav.MAVLink_hil_state_quaternion_message(
            int(self.v.t_s * 1e6), [float(x) for x in quaternion_from_R(s.R_ned_body)],
            *(float(w) for w in s.omega_body_radps), int(lat), int(lon), int(round(alt * 1000)),
            vn, ve, vd, air_cmps, air_cmps, ax, ay, az)

    def vfr_hud(self):
        s = self.v.state
        ground = math.hypot(s.v_ned_mps[0], s.v_ned_mps[1])
        air = float(np.linalg.norm(s.v_ned_mps - self.v.wind_ned_mps))
        mg = self.v.body.airframe.mass_kg * G_MPS2
        throttle = int(min(100, max(0, round(50 * s.thrust_n / mg))))
        heading = int(round(math.degrees(s.yaw_rad))) % 360
        alt = self.origin.alt_m - s.p_ned_m[2]
        return mav.MAVLink_vfr_hud_message(air, ground, heading, throttle, alt, -s.v_ned_mps[2])

    def system_time(self):
        return mav.MAVLink_system_time_message(int(time.time() * 1e6), self.time_boot_ms)

    def autopilot_version(self):
        major, minor, patch = self.flavour.version
        caps = (mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | self.flavour.capabilities)
        official = 255  # FIRMWARE_VERSION_TYPE_OFFICIAL
        version = (major << 24) | (minor << 16) | (patch << 8) | official
        return mav.MAVLink_autopilot_version_message(caps, version, 0, 0, 0, [0] * 8, [0] * 8,
                                                     [0] * 8, 0, 0, 0)


# Messages the server can stream, by name -> Sensors method.
STREAMABLE = {
    "HEARTBEAT": Sensors.heartbeat,
    "SYS_STATUS": Sensors.sys_status,
    "ATTITUDE": Sensors.attitude,
    "LOCAL_POSITION_NED": Sensors.local_position_ned,
    "GLOBAL_POSITION_INT": Sensors.global_position_int,
    "EXTENDED_SYS_STATE": Sensors.extended_sys_state,
    "ODOMETRY": Sensors.odometry,
    "GPS_RAW_INT": Sensors.gps_raw_int,
    "ALTITUDE": Sensors.altitude,
    "ESTIMATOR_STATUS": Sensors.estimator_status,
    "DISTANCE_SENSOR": Sensors.distance_sensor,
    "EKF_STATUS_REPORT": Sensors.ekf_status_report,
    "HOME_POSITION": Sensors.home_position,
    "GPS_GLOBAL_ORIGIN": Sensors.gps_global_origin,
    "SIM_STATE": Sensors.sim_state,
    "HIL_STATE_QUATERNION": Sensors.hil_state_quaternion,
    "VFR_HUD": Sensors.vfr_hud,
    "SYSTEM_TIME": Sensors.system_time,
    "AUTOPILOT_VERSION": Sensors.autopilot_version,
}
