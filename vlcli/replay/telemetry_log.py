"""A MAVLink telemetry log (``.tlog``) or an ArduPilot dataflash log (``.bin``), read with
pymavlink, as a :class:`vlcli.mavlink.telemetry.TelemetryStore` on the vehicle's clock
(``time_boot_s``: seconds since the autopilot booted)."""

from __future__ import annotations

import math
from pathlib import Path

from vlcli.errors import InputError
from vlcli.mavlink.telemetry import Attitude, Rangefinder, TelemetryStore

TLOG_TYPES = ["ATTITUDE", "DISTANCE_SENSOR"]
DATAFLASH_TYPES = ["ATT", "RFND"]


def read_telemetry(path: str | Path) -> tuple[TelemetryStore, dict]:
    """The store and what was read: ``{"attitude": n, "rangefinder": n, "start_s": ...,
    "end_s": ..., "attitudes": [Attitude...]}`` (vehicle clock). An unreadable file or one without attitude raises."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", source=str(path), field="--telemetry")
    from pymavlink import mavutil

    dataflash = path.suffix.lower() in (".bin", ".log")
    try:
        conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega") if not dataflash \
            else mavutil.mavlink_connection(str(path))
    except Exception as exc:  # pymavlink raises anything on a file it cannot open
        raise InputError(f"cannot read as a telemetry log: {exc}", source=str(path),
                         field="--telemetry") from None
    store = TelemetryStore(history_s=math.inf)
    counts = {"attitude": 0, "rangefinder": 0, "attitudes": []}
    times: list[float] = []
    types = DATAFLASH_TYPES if dataflash else TLOG_TYPES
    try:
        while True:
            msg = conn.recv_match(type=types)
            if msg is None:
                break
            record = _dataflash(msg) if dataflash else _tlog(msg)
            if record is None:
                continue
            store.add(record)
            counts["attitude" if isinstance(record, Attitude) else "rangefinder"] += 1
            if isinstance(record, Attitude):
                counts["attitudes"].append(record)
            times.append(record.time_boot_s)
    except Exception as exc:  # a truncated or corrupt tail: keep what was whole
        if not counts["attitude"]:
            raise InputError(f"cannot read as a telemetry log: {exc}", source=str(path),
                             field="--telemetry") from None
        counts["note"] = f"stopped reading at a damaged record ({exc})"
    finally:
        close = getattr(conn, "close", None)
        if close:
            close()
    if not counts["attitude"]:
        raise InputError("no attitude in this telemetry log (ATTITUDE in a tlog, ATT in a "
                         "dataflash log)", source=str(path), field="--telemetry")
    counts["start_s"], counts["end_s"] = min(times), max(times)
    return store, counts


def _tlog(msg):
    kind = msg.get_type()
    boot = getattr(msg, "time_boot_ms", None)
    if boot is None:
        return None
    t = boot / 1000.0
    if kind == "ATTITUDE":
        return Attitude(t, t, msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed,
                        msg.yawspeed)
    if kind == "DISTANCE_SENSOR" and msg.orientation == 25:  # facing down
        d, lo, hi = msg.current_distance / 100, msg.min_distance / 100, msg.max_distance / 100
        return Rangefinder(t, t, d, lo, hi, lo <= d <= hi)
    return None


def _dataflash(msg):
    kind = msg.get_type()
    t = getattr(msg, "TimeUS", None)
    if t is None:
        return None
    t = t / 1e6
    if kind == "ATT":
        return Attitude(t, t, math.radians(msg.Roll), math.radians(msg.Pitch),
                        math.radians(msg.Yaw))
    if kind == "RFND":
        d = float(getattr(msg, "Dist", math.nan))
        return Rangefinder(t, t, d, 0.0, math.inf, math.isfinite(d) and d > 0
                           and getattr(msg, "Stat", 4) == 4)
    return None
