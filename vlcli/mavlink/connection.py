"""Opening pymavlink connection strings, with one clear error line when it cannot be done.

Accepted, as MAVProxy users write them: a serial device (``/dev/ttyACM0``, ``COM3``; the baud
rate given apart), ``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen, one client at a
time), ``udpin:HOST:PORT`` (listen; answers every peer that has sent to it), ``udpout:HOST:PORT``
and ``udpbcast:HOST:PORT`` (send). Port 0 on ``tcpin:``/``udpin:`` takes a free port; see
:func:`bound_address`.

pymavlink's TCP classes print to stdout on a closed peer and stop accepting after one client;
the quiet subclasses here close the socket instead, accept the next client (``tcpin:``) and
reconnect (``tcp:``) at most once a second.
"""

from __future__ import annotations

import errno
import os
import re
import socket
import time

from vlcli.errors import InputError
from vlcli.mavlink.dialect import mavutil

_mu = mavutil()

NETWORK_SCHEMES = ("tcp", "tcpin", "udp", "udpin", "udpout", "udpbcast")
_HOST_PORT = re.compile(r"^(?P<host>[^:\s]+):(?P<port>\d{1,5})$")


def _reset_parser(conn) -> None:
    """Forget a half-read packet (the peer that sent it is gone)."""
    conn.mav.buf = bytearray()
    conn.mav.buf_index = 0
    conn.mav.expected_length = _mu.mavlink.HEADER_LEN_V1 + 2


def _tune(sock: socket.socket) -> None:
    sock.setblocking(False)
    sock.setsockopt(socket.SOL_TCP, socket.TCP_NODELAY, 1)


class _QuietSocket:
    """Reads and writes on ``self.port`` that close it on any error instead of printing."""

    def _drop(self):
        if self.port is not None:
            try:
                self.port.close()
            except OSError:
                pass
        self.port = None
        _reset_parser(self)

    def _read(self, n):
        if n is None:
            n = self.mav.bytes_needed()
        try:
            data = self.port.recv(n)
        except BlockingIOError:
            return b""
        except OSError:
            self._drop()
            return b""
        if not data:  # orderly close by the peer
            self._drop()
        return data

    def write(self, buf):
        if self.port is None:
            return
        try:
            self.port.send(buf)
        except BlockingIOError:
            pass  # a peer that stopped reading: drop the packet rather than stall the sender
        except OSError:
            self._drop()


class QuietTcp(_QuietSocket, _mu.mavtcp):
    """``tcp:`` client: a closed peer closes the socket; reconnects at most once a second."""

    def __init__(self, device: str, **kwargs):
        self._next_try_s = 0.0
        super().__init__(device, retries=0, **kwargs)

    def _drop(self):
        super()._drop()
        self._next_try_s = time.monotonic() + 1.0

    def reconnect(self):
        if self.port is not None or time.monotonic() < self._next_try_s:
            return
        self._next_try_s = time.monotonic() + 1.0
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.settimeout(0.2)
        try:
            sock.connect(self.destination_addr)
        except OSError:
            sock.close()
            return
        _tune(sock)
        self.port = sock
        self.fd = sock.fileno()

    def recv(self, n=None):
        if self.port is None:
            self.reconnect()
            if self.port is None:
                return b""
        return self._read(n)

    def select(self, timeout):
        if self.port is None:
            time.sleep(min(timeout, 0.05))
            return False
        return super().select(timeout)

    def close(self):
        self._drop()


class QuietTcpIn(_QuietSocket, _mu.mavtcpin):
    """``tcpin:`` server: one client at a time; when it goes, the next one is accepted."""

    def _drop(self):
        super()._drop()
        self.fd = self.listen.fileno()

    def recv(self, n=None):
        if self.port is None:
            try:
                sock, _ = self.listen.accept()
            except OSError:
                return b""
            _tune(sock)
            self.port = sock
            self.fd = sock.fileno()
        return self._read(n)

    @property
    def has_client(self) -> bool:
        return self.port is not None


def parse_spec(spec: str, *, option: str = "--mavlink") -> tuple[str, str]:
    """``(scheme, rest)`` of a connection string; ``scheme`` is ``"serial"`` for a device."""
    text = (spec or "").strip()
    if not text:
        raise InputError("empty connection string", field=option)
    scheme, sep, rest = text.partition(":")
    if sep and scheme in NETWORK_SCHEMES:
        m = _HOST_PORT.match(rest)
        if not m or int(m["port"]) > 65535:
            raise InputError(f"{text!r}: expected {scheme}:HOST:PORT, e.g. {scheme}:127.0.0.1:5760",
                             field=option)
        return scheme, rest
    if text.startswith("/dev/") or re.fullmatch(r"COM\d+", text, re.IGNORECASE) or (
            os.path.exists(text) and not os.path.isfile(text)):
        return "serial", text
    raise InputError(
        f"{text!r} is not a MAVLink connection string (a serial device such as /dev/ttyACM0, "
        "or tcp:, tcpin:, udpin:, udpout:, udpbcast: HOST:PORT)", field=option)


def open_connection(spec: str, *, baud: int = 115200, source_system: int = 255,
                    source_component: int = 0, option: str = "--mavlink",
                    connect_timeout_s: float = 5.0):
    """A pymavlink connection for ``spec``; anything that stops it is one :class:`InputError`."""
    scheme, rest = parse_spec(spec, option=option)
    ids = dict(source_system=source_system, source_component=source_component)
    where = f"{option} {spec}"
    try:
        if scheme == "tcp":
            return _connect_tcp(rest, ids, connect_timeout_s)
        if scheme == "tcpin":
            return QuietTcpIn(rest, **ids)
        if scheme in ("udpin", "udp"):
            return _mu.mavudp(rest, input=True, **ids)
        if scheme == "udpout":
            return _mu.mavudp(rest, input=False, **ids)
        if scheme == "udpbcast":
            return _mu.mavudp(rest, input=False, broadcast=True, **ids)
        return _open_serial(rest, baud, ids)
    except InputError:
        raise
    except socket.gaierror as exc:
        raise InputError(f"unknown host ({exc.strerror})", field=where) from None
    except OSError as exc:
        raise InputError(_os_error_text(exc, scheme), field=where) from None
    except Exception as exc:  # pyserial and pymavlink raise their own types
        raise InputError(f"cannot open: {exc}", field=where) from None


def _connect_tcp(rest: str, ids: dict, timeout_s: float):
    deadline = time.monotonic() + max(0.0, timeout_s)
    while True:
        try:
            return QuietTcp(rest, **ids)
        except ConnectionRefusedError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)


def _open_serial(device: str, baud: int, ids: dict):
    if not os.path.exists(device) and not device.upper().startswith("COM"):
        raise FileNotFoundError(errno.ENOENT, "no such device", device)
    return _mu.mavserial(device, baud=baud, **ids)


def _os_error_text(exc: OSError, scheme: str) -> str:
    code = exc.errno
    if code == errno.EADDRINUSE:
        return "port in use (another vl sim, SITL, MAVProxy or ground station has it)"
    if code == errno.EADDRNOTAVAIL:
        return "address not available on this machine"
    if code == errno.ECONNREFUSED:
        return ("connection refused: nothing is listening there (is the vehicle, SITL or vl sim "
                "running?)")
    if code == errno.ENOENT:
        return "no such device: is the autopilot plugged in (ls /dev/serial/by-id)?"
    if code in (errno.EACCES, errno.EPERM):
        hint = " (add yourself to the dialout group)" if scheme == "serial" else ""
        return f"permission denied{hint}"
    if code == errno.EBUSY:
        return "device busy: another program (MAVProxy, a ground station) holds it"
    return f"cannot open: {exc.strerror or exc}"


def bound_address(conn) -> str | None:
    """For a listening connection, the string a client would use (``tcp:127.0.0.1:PORT``)."""
    if isinstance(conn, _mu.mavtcpin):
        host, port = conn.listen.getsockname()[:2]
        return f"tcp:{host}:{port}"
    if isinstance(conn, _mu.mavudp) and conn.udp_server:
        host, port = conn.port.getsockname()[:2]
        return f"udpout:{host}:{port}"
    return None
