"""Where the ``sim`` camera's pose comes from: the MAVLink message a simulator (or the vehicle)
sends, turned into a :class:`TruePose` in the local NED frame.

In order of preference, chosen from what arrives:

- ``SIM_STATE`` (ArduPilot SITL, ``vl sim``): the simulator's truth, global; dated by the
  ATTITUDE sent in the same tick (it has no time field);
- ``HIL_STATE_QUATERNION`` (PX4 SIH): the truth, global, with its own ``time_usec``;
- ``ODOMETRY`` / ``LOCAL_POSITION_NED`` + ``ATTITUDE``: the vehicle's *estimate* in its local
  frame, a last resort for a simulator that sends no truth: the render then shows what the EKF
  believes, not where the vehicle is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlcli.frames import Origin, R_ned_body_from_quaternion, global_to_ned
from vlcli.sim.dynamics import exp_so3

TRUTH_KINDS = ("SIM_STATE", "HIL_STATE_QUATERNION")  # the simulator's truth, best first
ESTIMATE_KINDS = ("ODOMETRY", "LOCAL_POSITION_NED")  # the vehicle's estimate, best first
GLOBAL_KINDS = TRUTH_KINDS  # placed in the local frame through GPS_GLOBAL_ORIGIN
POSE_KINDS = TRUTH_KINDS + ESTIMATE_KINDS

DESCRIPTIONS = {
    "SIM_STATE": "SIM_STATE (the simulator's truth)",
    "HIL_STATE_QUATERNION": "HIL_STATE_QUATERNION (the simulator's truth, as PX4's SIH sends "
                            "it)",
    "ODOMETRY": "ODOMETRY: the vehicle's estimate, not the truth (the simulator sends neither "
                "SIM_STATE nor HIL_STATE_QUATERNION)",
    "LOCAL_POSITION_NED": "LOCAL_POSITION_NED + ATTITUDE: the vehicle's estimate, not the truth "
                          "(the simulator sends neither SIM_STATE nor HIL_STATE_QUATERNION)",
}


@dataclass(frozen=True)
class TruePose:
    """The vehicle's pose at one instant, in the local NED frame."""

    time_boot_s: float
    p_ned_m: np.ndarray
    R_ned_body: np.ndarray
    v_ned_mps: np.ndarray
    omega_body_radps: np.ndarray

    def at(self, dt_s: float) -> "TruePose":
        """Extrapolated ``dt_s`` later at constant velocity and body rates."""
        return TruePose(self.time_boot_s + dt_s, self.p_ned_m + self.v_ned_mps * dt_s,
                        self.R_ned_body @ exp_so3(self.omega_body_radps * dt_s),
                        self.v_ned_mps, self.omega_body_radps)


def _pose(time_boot_s, p_ned_m, R_ned_body, v_ned_mps, omega_body_radps):
    return TruePose(time_boot_s, np.asarray(p_ned_m, dtype=float), R_ned_body,
                    np.asarray(v_ned_mps, dtype=float),
                    np.asarray(omega_body_radps, dtype=float))


def from_sim_state(msg, origin: Origin, time_boot_s: float):
    """SIM_STATE: lat_int/lon_int (1e-7 degree) when sent, else lat/lon."""
    lat = msg.lat_int if getattr(msg, "lat_int", 0) else int(round(msg.lat * 1e7))
    lon = msg.lon_int if getattr(msg, "lon_int", 0) else int(round(msg.lon * 1e7))
    return _pose(time_boot_s, global_to_ned(origin, lat, lon, msg.alt),
                 R_ned_body_from_quaternion((msg.q1, msg.q2, msg.q3, msg.q4)),
                 (msg.vn, msg.ve, msg.vd), (msg.xgyro, msg.ygyro, msg.zgyro))


def from_hil_state_quaternion(msg, origin: Origin):
    """HIL_STATE_QUATERNION: degE7, altitude AMSL in mm, NED velocity in cm/s, body rates."""
    return _pose(msg.time_usec * 1e-6, global_to_ned(origin, msg.lat, msg.lon, msg.alt * 1e-3),
                 R_ned_body_from_quaternion(tuple(msg.attitude_quaternion)),
                 (msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01),
                 (msg.rollspeed, msg.pitchspeed, msg.yawspeed))


def from_odometry(msg):
    """ODOMETRY in MAV_FRAME_LOCAL_NED (or LOCAL_FRD), velocity in the body frame as PX4
    sends it (child frame BODY_FRD)."""
    R = R_ned_body_from_quaternion(tuple(msg.q))
    v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
    if msg.child_frame_id == 12:  # MAV_FRAME_BODY_FRD
        v = R @ v
    return _pose(msg.time_usec * 1e-6, (msg.x, msg.y, msg.z), R, v,
                 (msg.rollspeed, msg.pitchspeed, msg.yawspeed))


def from_local_position(msg, attitude):
    """LOCAL_POSITION_NED with the ATTITUDE (vlcli.mavlink.telemetry.Attitude) of its time."""
    return _pose(msg.time_boot_ms * 1e-3, (msg.x, msg.y, msg.z), attitude.R_ned_body,
                 (msg.vx, msg.vy, msg.vz),
                 (attitude.rollspeed_radps, attitude.pitchspeed_radps, attitude.yawspeed_radps))


def usable(msg) -> bool:
    """A pose message the camera can place (ODOMETRY only in a local NED-aligned frame)."""
    if msg.get_type() == "ODOMETRY":
        return msg.frame_id in (1, 20)  # MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_FRD
    return True
