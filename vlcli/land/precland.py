"""Controller ``precland``: ArduPilot flies the landing itself (LAND with precision landing);
vl tells it where the pad is with LANDING_TARGET, as AC_PrecLand_MAVLink reads it.

ArduPilot takes ``frame`` MAV_FRAME_BODY_FRD; with ``position_valid`` it uses x/y/z divided by
``distance`` as the line of sight and ``distance`` as the range, otherwise the line of sight
(-tan(angle_y), tan(angle_x), 1) and its rangefinder. Both forms are filled with the same
direction. A measurement is valid there for 1 s; PLND_LAG is the age of what it receives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlcli.errors import InputError
from vlcli.types import Command, TargetState

PARAMS = ("PLND_ENABLED", "PLND_TYPE", "PLND_EST_TYPE", "PLND_LAG", "PLND_RET_MAX",
          "PLND_TIMEOUT", "PLND_XY_DIST_MAX", "PLND_STRICT", "RNGFND1_TYPE", "RNGFND1_ORIENT",
          "RNGFND1_MAX_CM")
PLND_TYPE_MAVLINK = 1
PLND_TYPES = {0: "none", 1: "MAVLink (companion computer)", 2: "IRLock", 3: "SITL Gazebo",
              4: "SITL"}


@dataclass(frozen=True)
class ParamReport:
    notes: tuple[str, ...]  # for the pilot, e.g. the estimator type and the lag
    lag_s: float | None
    rangefinder: bool


def check_params(params: dict[str, float | None], device: str = "") -> ParamReport:
    """Refuse (InputError, exit 2) unless precision landing takes LANDING_TARGET; ``params``
    holds what the autopilot answered, ``None`` for a parameter it does not have."""
    where = f"--device {device}" if device else None
    enabled, kind = params.get("PLND_ENABLED"), params.get("PLND_TYPE")
    if enabled is None:
        raise InputError("the autopilot has no PLND_ENABLED parameter: its firmware was built "
                         "without precision landing (ArduCopter has it from 3.4 on)", field=where)
    if int(enabled) != 1 or kind is None or int(kind) != PLND_TYPE_MAVLINK:
        now = f"PLND_ENABLED={int(enabled)}"
        if kind is not None:
            now += f", PLND_TYPE={int(kind)} ({PLND_TYPES.get(int(kind), 'unknown')})"
        raise InputError(
            f"precision landing does not take a companion's LANDING_TARGET ({now}): set "
            "PLND_ENABLED=1 and PLND_TYPE=1 (MAVLink), then reboot the autopilot (ArduPilot "
            "creates the precision-landing backend at boot)", field=where)
    notes = []
    est = params.get("PLND_EST_TYPE")
    if est is not None:
        notes.append(f"PLND_EST_TYPE={int(est)} ("
                     f"{'Kalman filter' if int(est) == 1 else 'raw sensor'})")
    lag = params.get("PLND_LAG")
    rng_type = params.get("RNGFND1_TYPE")
    rangefinder = rng_type is not None and int(rng_type) != 0
    if not rangefinder:
        notes.append("no rangefinder (RNGFND1_TYPE=0): vl sends the range with every target, "
                     "but ArduPilot lands more softly with one (RNGFND1_ORIENT=25, down)")
    return ParamReport(tuple(notes), lag, rangefinder)


def lag_advice(measured_latency_s: float, lag_s: float | None) -> str | None:
    """What to tell the pilot when PLND_LAG is far from the measured latency."""
    if lag_s is None or not math.isfinite(measured_latency_s):
        return None
    suggested = min(0.25, round(measured_latency_s, 3))  # PLND_LAG's range is 0.02-0.25 s
    if abs(suggested - lag_s) <= 0.01:
        return None
    return (f"measured latency {measured_latency_s * 1000:.0f} ms (capture to LANDING_TARGET); "
            f"PLND_LAG is {lag_s:.3f} s: set PLND_LAG={max(0.02, suggested):.3f}")


@dataclass(frozen=True)
class PrecLandConfig:
    lock_fixes: int = 3  # consecutive valid states before the target counts as locked
    max_stale_s: float = 0.5  # older states are not sent


class PrecLandController:
    def __init__(self, config: dict | None = None):
        config = dict(config or {})
        self.config = PrecLandConfig(**{k: v for k, v in config.items()
                                        if k in PrecLandConfig.__dataclass_fields__})
        self._fixes = 0
        self._last_fix_t_s: float | None = None

    def locked(self) -> bool:
        return self._fixes >= self.config.lock_fixes

    def step(self, state: TargetState, telemetry) -> Command:
        """LANDING_TARGET for ``state``; ``telemetry.attitude`` is the attitude at ``state.t_s``
        (the body frame the target is given in)."""
        fresh = state.valid and state.stale_s <= self.config.max_stale_s
        if not fresh:
            self._fixes = 0
            return Command("none", state.t_s, reason="no fresh target")
        if state.stale_s == 0.0 and state.t_s != self._last_fix_t_s:
            self._fixes += 1
            self._last_fix_t_s = state.t_s
        attitude = getattr(telemetry, "attitude", None)
        if attitude is None:
            return Command("none", state.t_s, reason="no attitude")
        p_body = attitude.R_ned_body.T @ np.asarray(state.position_ned_m, dtype=float)
        distance = float(np.linalg.norm(p_body))
        if not distance > 0 or p_body[2] <= 0:
            return Command("none", state.t_s, reason="target not below the vehicle")
        return Command("landing_target", state.t_s, position_body_frd_m=p_body,
                       distance_m=distance, angle_x_rad=math.atan2(p_body[1], p_body[2]),
                       angle_y_rad=math.atan2(-p_body[0], p_body[2]))
