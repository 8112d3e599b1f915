"""pymavlink set up once for vl: MAVLink 2 (signing, extension fields), ArduPilot dialect.

pymavlink picks its wire protocol and dialect from process-wide environment variables when
``mavutil`` is imported; every vl module gets ``mavutil`` from here so both are right.
"""

from __future__ import annotations

import os

DIALECT = "ardupilotmega"


def mavutil():
    """pymavlink's ``mavutil`` module, switched to MAVLink 2 and the ArduPilot dialect."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as mu

    if mu.mavlink.WIRE_PROTOCOL_VERSION != "2.0" or mu.current_dialect != DIALECT:
        mu.set_dialect(DIALECT)
    return mu


def mavlink():
    """The MAVLink 2 ArduPilot dialect module (message classes and constants)."""
    return mavutil().mavlink
