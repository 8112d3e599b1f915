"""A MAVLink telemetry log (``.tlog``) or an ArduPilot dataflash log (``.bin``), read with
pymavlink, as a :class:`vlcli.mavlink.telemetry.TelemetryStore` on the vehicle's clock
(``time_boot_s``: seconds since the autopilot booted)."""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import sys
import tempfile
from pathlib import Path

from vlcli.errors import InputError
from vlcli.mavlink.telemetry import Attitude, Rangefinder, TelemetryStore

TLOG_TYPES = ["ATTITUDE", "DISTANCE_SENSOR"]
DATAFLASH_TYPES = ["ATT", "RFND"]
ROTATION_PITCH_270 = 25  # MAV_SENSOR_ROTATION_PITCH_270, ArduPilot's RNGFNDx_ORIENT: down
RANGEFINDER_GOOD = 4  # RangeFinder::Status::Good in RFND.Stat


def read_telemetry(path: str | Path) -> tuple[TelemetryStore, dict]:
    """The store and what was read: ``{"attitude": n, "rangefinder": n, "start_s": ...,
    "end_s": ..., "attitudes": [Attitude...]}`` (vehicle clock), and ``note`` (a damaged
    tail) or ``left_out`` (lines) when something was not used. An unreadable file or one
    without attitude raises."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", source=str(path), field="--telemetry")
    counts = {"attitude": 0, "rangefinder": 0, "attitudes": []}
    if path.stat().st_size == 0:
        raise InputError("the file is empty", source=str(path), field="--telemetry")
    with _chatter_caught() as chatter:
        store, times = _read(path, counts)
    unparsed = _unparsed_bytes("".join(chatter))
    if not counts["attitude"]:
        raise InputError("no attitude in this telemetry log (ATTITUDE in a tlog, ATT in a "
                         "dataflash log)" + (f"; {unparsed} bytes were no dataflash record"
                                             if unparsed else ""),
                         source=str(path), field="--telemetry")
    if unparsed:
        counts.setdefault("left_out", []).append(
            f"{unparsed} bytes that are no dataflash record (damaged or foreign data)")
    counts["start_s"], counts["end_s"] = min(times), max(times)
    return store, counts


def _unparsed_bytes(said: str) -> int:
    """How many bytes DFReader could not parse, from what it said: its indexer names each
    byte ("bad header ... at OFFSET"), its reader each run ("Skipped N bad bytes")."""
    offsets = set(re.findall(r"bad header .*? at (\d+)", said))
    runs = sum(int(n) for n in re.findall(r"Skipped (\d+) bad bytes", said))
    return max(len(offsets), runs)


@contextlib.contextmanager
def _chatter_caught():
    """pymavlink's DFReader reports each byte it cannot parse on stderr ("bad header ..."),
    from Python and from its C indexer: a line a byte would flood the terminal, so both are
    caught (file descriptors 1 and 2 as well) and, once done, left as text in the list."""
    said: list[str] = []
    text = io.StringIO()
    with tempfile.TemporaryFile() as tmp:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            with contextlib.redirect_stdout(text), contextlib.redirect_stderr(text):
                yield said
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            said.append(text.getvalue() + tmp.read().decode("utf-8", "replace"))


def _open(path: Path):
    """pymavlink's reader for the file: the dataflash readers for .bin/.px4log and a text
    .log, the tlog reader for anything else. Not ``mavutil.mavlink_connection``: it guesses
    from the name, and a path with ``/bin/`` in it is run as a program, one with a colon
    opened as a UDP socket."""
    from pymavlink import DFReader, mavutil

    suffix = path.suffix.lower()
    if suffix in (".bin", ".px4log"):
        return DFReader.DFReader_binary(str(path)), True
    if suffix == ".log":
        if not DFReader.DFReader_is_text_log(str(path)):
            raise InputError("a .log must be a dataflash text log (FMT lines); give a "
                             "binary log as .bin, a MAVLink log as .tlog", source=str(path),
                             field="--telemetry")
        return DFReader.DFReader_text(str(path)), True
    mavutil.set_dialect("ardupilotmega")
    return mavutil.mavmmaplog(str(path)), False


def _read(path: Path, counts: dict) -> tuple[TelemetryStore, list[float]]:
    try:
        conn, dataflash = _open(path)
    except InputError:
        raise
    except Exception as exc:  # pymavlink raises anything on a file it cannot open
        raise InputError(f"cannot read as a telemetry log: {exc}", source=str(path),
                         field="--telemetry") from None
    store = TelemetryStore(history_s=math.inf)
    times: list[float] = []
    down: dict = {}  # the downward rangefinder instance of a dataflash log
    types = DATAFLASH_TYPES if dataflash else TLOG_TYPES
    try:
        while True:
            msg = conn.recv_match(type=types)
            if msg is None:
                break
            record = _dataflash(msg, down) if dataflash else _tlog(msg)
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
    for instance, orient in sorted(down.get("others", ())):
        counts.setdefault("left_out", []).append(
            f"RFND instance {instance} (Orient {orient}): not the downward rangefinder "
            f"(instance {down['instance']})" if orient == ROTATION_PITCH_270 else
            f"RFND instance {instance} (Orient {orient}): not facing down")
    return store, times


def _tlog(msg):
    kind = msg.get_type()
    boot = getattr(msg, "time_boot_ms", None)
    if boot is None:
        return None
    t = boot / 1000.0
    if kind == "ATTITUDE":
        return Attitude(t, t, msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed,
                        msg.yawspeed)
    if kind == "DISTANCE_SENSOR" and msg.orientation == ROTATION_PITCH_270:
        d, lo, hi = msg.current_distance / 100, msg.min_distance / 100, msg.max_distance / 100
        return Rangefinder(t, t, d, lo, hi, lo <= d <= hi)
    return None


def _dataflash(msg, down: dict):
    """ATT (degrees; yaw 0-360) and RFND (Dist in metres once DFReader has scaled it; Stat 4 is
    Good). Only one downward rangefinder (Orient 25; logs older than Orient have one) is the
    height: the first instance seen facing down, others (forward, upward) are left out."""
    kind = msg.get_type()
    t = getattr(msg, "TimeUS", None)
    if t is None:
        return None
    t = t / 1e6
    if kind == "ATT":
        return Attitude(t, t, math.radians(msg.Roll), math.radians(msg.Pitch),
                        math.radians(msg.Yaw))
    if kind == "RFND":
        orient, instance = getattr(msg, "Orient", ROTATION_PITCH_270), getattr(msg, "Instance", 0)
        if orient != ROTATION_PITCH_270 or down.setdefault("instance", instance) != instance:
            down.setdefault("others", set()).add((instance, orient))
            return None
        d = float(getattr(msg, "Dist", math.nan))
        return Rangefinder(t, t, d, 0.0, math.inf, math.isfinite(d) and d > 0
                           and getattr(msg, "Stat", RANGEFINDER_GOOD) == RANGEFINDER_GOOD)
    return None
