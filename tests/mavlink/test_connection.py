"""Connection strings: what opens, and one clear error naming the string for what does not."""

import socket
import time

import pytest

from vlcli.errors import InputError
from vlcli.mavlink.connection import bound_address, open_connection, parse_spec
from vlcli.mavlink.dialect import mavlink

mav = mavlink()


@pytest.mark.parametrize("spec, parsed", [
    ("tcp:127.0.0.1:5760", ("tcp", "127.0.0.1:5760")),
    ("udpin:0.0.0.0:14550", ("udpin", "0.0.0.0:14550")),
    ("udpout:localhost:14550", ("udpout", "localhost:14550")),
    ("/dev/ttyACM0", ("serial", "/dev/ttyACM0")),
    ("COM3", ("serial", "COM3")),
])
def test_parse(spec, parsed):
    assert parse_spec(spec) == parsed


@pytest.mark.parametrize("spec, message", [
    ("", "--mavlink: empty connection string"),
    ("tcp:5760", "--mavlink: 'tcp:5760': expected tcp:HOST:PORT, e.g. tcp:127.0.0.1:5760"),
    ("udpin:127.0.0.1:99999", "--mavlink: 'udpin:127.0.0.1:99999': expected udpin:HOST:PORT"),
    ("flight.tlog", "--mavlink: 'flight.tlog' is not a MAVLink connection string"),
])
def test_bad_strings(spec, message):
    with pytest.raises(InputError) as exc:
        parse_spec(spec)
    assert str(exc.value).startswith(message) and exc.value.exit_code == 2


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_errors_name_the_string_and_the_cause():
    port = free_port()
    with pytest.raises(InputError, match=rf"--device tcp:127.0.0.1:{port}: connection refused: "
                                         "nothing is listening there"):
        open_connection(f"tcp:127.0.0.1:{port}", option="--device", connect_timeout_s=0.2)
    with pytest.raises(InputError, match="--mavlink /dev/ttyVL_NONE: no such device"):
        open_connection("/dev/ttyVL_NONE")
    server = open_connection("tcpin:127.0.0.1:0")
    try:
        taken = bound_address(server).split(":", 1)[1]
        with pytest.raises(InputError, match=rf"--mavlink tcpin:{taken}: port in use"):
            open_connection(f"tcpin:{taken}")
    finally:
        server.close()


def pump(conn, kind, timeout_s=2.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=kind, blocking=True, timeout=0.05)
        if msg is not None:
            return msg
    return None


def test_tcpin_serves_the_next_client_when_one_leaves():
    server = open_connection("tcpin:127.0.0.1:0", source_system=1, source_component=1)
    address = bound_address(server)
    try:
        for n in range(2):
            client = open_connection(address)
            deadline = time.monotonic() + 2
            got = None
            while got is None and time.monotonic() < deadline:
                server.recv_msg()  # accepts the client
                server.mav.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                          0, n, 0)
                got = pump(client, "HEARTBEAT", 0.1)
            assert got is not None and got.custom_mode == n
            client.close()
            time.sleep(0.1)
            server.recv_msg()  # notices the close
            assert not server.has_client
    finally:
        server.close()


def test_serial_device(tmp_path):
    """A pseudo-terminal stands in for the autopilot's USB port."""
    import os
    import pty

    master, slave = pty.openpty()
    conn = open_connection(os.ttyname(slave), baud=57600)
    try:
        sender = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        heartbeat = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR,
                                                  mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 9, 0, 3)
        buf = heartbeat.pack(sender)
        deadline = time.monotonic() + 2
        got = None
        while got is None and time.monotonic() < deadline:
            os.write(master, bytes(buf))
            got = pump(conn, "HEARTBEAT", 0.1)
        assert got is not None and got.custom_mode == 9
    finally:
        conn.close()
        os.close(master)
        os.close(slave)
