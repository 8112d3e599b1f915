"""The web view's server: aiohttp on a thread of its own, beside the landing loop.

``/`` the page, ``/state`` the :class:`~vlcli.web.view.LiveView`'s snapshot as JSON,
``/stream.mjpg`` the annotated camera as multipart MJPEG, and only with ``control`` a
``POST /abort`` that needs the token made at start-up. The socket is bound before anything
flies (a port in use or a bad host is an :class:`~vlcli.errors.InputError`); afterwards nothing
the server meets (a client leaving mid-stream, a slow reader, an encoder failure) reaches the
loop: it becomes a note. One encoder, at most ``max_fps`` images a second and only while a
stream client is connected, draws and encodes the newest frame on a worker thread; each client
is sent the newest image when it is ready for one, so a slow client skips images and nobody
waits for it.
"""

from __future__ import annotations

import asyncio
import errno
import hmac
import json
import logging
import secrets
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from importlib import resources

from vlcli.errors import InputError
from vlcli.web.view import LiveView

BOUNDARY = "vlframe"
MAX_BUFFERED_BYTES = 256 * 1024  # a client with this much unsent: it skips images
SEND_BUFFER_BYTES = 64 * 1024  # the kernel's share: a slow client cannot queue seconds of video
STATE_CACHE_S = 0.25  # clients polling /state share one snapshot this long (the page: 4 Hz)
LOCAL_HOSTS = ("127.0.0.1", "::1", "localhost")


def parse_bind(text: str, option: str = "--web") -> tuple[str, int]:
    """``PORT`` (127.0.0.1), ``HOST:PORT`` or ``[IPV6]:PORT`` -> (host, port); port 0 picks a
    free one."""
    spec = text.strip()
    host, port_text = "127.0.0.1", spec
    if spec.startswith("["):
        end = spec.find("]")
        if end < 0 or spec[end + 1:end + 2] != ":":
            raise InputError(f"{text!r}: expected [IPV6]:PORT", field=option)
        host, port_text = spec[1:end], spec[end + 2:]
    elif ":" in spec:
        host, _, port_text = spec.rpartition(":")
        if ":" in host:
            raise InputError(f"{text!r}: an IPv6 host goes in brackets, [::1]:8080",
                             field=option)
    if not host:
        raise InputError(f"{text!r}: no host before the ':' (give [HOST:]PORT)", field=option)
    if not port_text.isdigit() or int(port_text) > 65535:
        raise InputError(f"{text!r}: the port is not a number in 0..65535 (give [HOST:]PORT, "
                         "e.g. 8080 or 0.0.0.0:8080)", field=option)
    return host, int(port_text)


def bind_socket(host: str, port: int, option: str = "--web") -> socket.socket:
    """A listening socket on ``host:port``, or one InputError line saying why not."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"cannot listen on {host!r}: not an address or a known host name "
                         f"({why})", field=option) from None
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(64)
        sock.setblocking(False)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            why = f"port {port} on {host} is in use (another vl or another server): give " \
                  "another port"
        elif exc.errno == errno.EADDRNOTAVAIL:
            why = f"{host} is not an address of this machine (0.0.0.0 listens on all of them)"
        elif exc.errno == errno.EACCES:
            why = f"port {port} needs privileges: give one above 1023"
        else:
            why = f"cannot listen on {host}:{port}: {exc.strerror or exc}"
        raise InputError(why, field=option) from None
    return sock


class WebServer:
    """Serves ``view``; :meth:`start` before the flight, :meth:`close` after it.

    ``on_abort(reason)`` (with ``control``) asks the loop to stop as a pilot's abort does and
    returns None when taken, else why not; ``notice(text)`` is told of clients and refusals
    (from the server's thread: it must be thread-safe and quick)."""

    def __init__(self, view: LiveView, bind: str, *, option: str = "--web",
                 control: bool = False, on_abort: Callable[[str], str | None] | None = None,
                 notice: Callable[[str], None] | None = None, max_fps: float = 10.0,
                 max_width_px: int = 640):
        self.view = view
        self.option = option
        self.host, port = parse_bind(bind, option)
        self._sock = bind_socket(self.host, port, option)
        self.port = self._sock.getsockname()[1]
        self.control = control
        self.token = secrets.token_urlsafe(16) if control else None
        self.on_abort = on_abort
        self.notice = notice
        self.max_fps = max_fps
        self.max_width_px = max_width_px
        self.stream_clients = 0
        self.images_encoded = self.images_sent = self.images_skipped = 0
        self.refused = 0
        self.notes: list[str] = []
        self._jpeg: bytes | None = None
        self._state_text: tuple[float, str] | None = None
        self._jpeg_seq = 0
        self._closing = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._failed: str | None = None
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="vl-web-encode")
        pad = view.pad
        self._axis_m = 0.1 if pad is None else max(0.05, 0.25 * float(max(pad.size_m)))
        self._page = resources.files("vlcli.web").joinpath("page.html").read_text("utf-8")

    @property
    def url(self) -> str:
        host = self.host if ":" not in self.host else f"[{self.host}]"
        if host in ("0.0.0.0", "[::]"):
            host = socket.gethostname()
        return f"http://{host}:{self.port}/"

    @property
    def local_only(self) -> bool:
        return self.host in LOCAL_HOSTS

    def start(self, timeout_s: float = 10.0) -> "WebServer":
        self._thread = threading.Thread(target=self._serve, name="vl-web", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s) or self._failed is not None:
            self.close()
            raise InputError(f"the web view did not start: {self._failed or 'timed out'}",
                             field=self.option)
        return self

    def close(self) -> None:
        """Stops serving (the stream's clients see their stream end); never raises."""
        self._closing = True
        loop = self._loop
        try:
            if loop is not None and not loop.is_closed():
                loop.call_soon_threadsafe(loop.stop)  # queued: stops it even before it runs
            if self._thread is not None:
                self._thread.join(timeout=5.0)
        except Exception:  # noqa: BLE001 - closing must not affect the run's end
            pass
        self._pool.shutdown(wait=False, cancel_futures=True)
        try:
            self._sock.close()
        except OSError:
            pass

    # --- the server's thread --------------------------------------------------------------

    def _serve(self) -> None:
        from aiohttp import web

        loop = asyncio.new_event_loop()
        self._loop = loop
        loop.set_exception_handler(lambda _loop, context: self._note(
            f"server: {context.get('message')}: {context.get('exception')!r}"))
        said = _ServerLog(self._note)
        logging.getLogger("aiohttp").addHandler(said)
        runner = None
        try:
            app = web.Application()
            app.router.add_get("/", self._index)
            app.router.add_get("/state", self._state)
            app.router.add_get("/stream.mjpg", self._stream)
            if self.control:
                app.router.add_post("/abort", self._abort)
            runner = web.AppRunner(app, handle_signals=False, access_log=None,
                                   shutdown_timeout=1.0)
            loop.run_until_complete(runner.setup())
            site = web.SockSite(runner, self._sock)
            loop.run_until_complete(site.start())
            self._cond = asyncio.Condition()
            encoder = loop.create_task(self._encoder())
            self._ready.set()
            loop.run_forever()
            encoder.cancel()
        except Exception as exc:  # noqa: BLE001 - said by start(), never raised into the loop
            self._failed = f"{type(exc).__name__}: {exc}"
            self._ready.set()
        finally:
            try:
                if runner is not None:
                    loop.run_until_complete(runner.cleanup())
            except Exception:  # noqa: BLE001
                pass
            loop.close()
            logging.getLogger("aiohttp").removeHandler(said)

    def _note(self, text: str) -> None:
        self.notes.append(text)
        self.view.note(text)
        if self.notice is not None:
            try:
                self.notice(text)
            except Exception:  # noqa: BLE001 - a note that cannot be said is dropped
                pass

    async def _index(self, request):
        from aiohttp import web

        page = self._page.replace("__CONTROL__", "true" if self.control else "false")
        return web.Response(text=page, content_type="text/html",
                            headers={"Cache-Control": "no-cache"})

    def snapshot(self) -> dict:
        state = self.view.snapshot()
        state["web"] = {"control": self.control, "stream_clients": self.stream_clients,
                        "stream_max_fps": self.max_fps, "images_encoded": self.images_encoded,
                        "images_sent": self.images_sent,
                        "images_skipped": self.images_skipped, "refused": self.refused}
        return state

    async def _state(self, request):
        from aiohttp import web

        now = time.monotonic()
        if self._state_text is None or now - self._state_text[0] >= STATE_CACHE_S:
            try:
                self._state_text = (now, json.dumps(self.snapshot(), allow_nan=False))
            except Exception as exc:  # noqa: BLE001 - a note and a 500, the flight goes on
                self._note(f"/state cannot be written: {type(exc).__name__}: {exc}")
                return web.json_response({"error": "the state cannot be written"}, status=500)
        return web.Response(text=self._state_text[1],
                            content_type="application/json",
                            headers={"Cache-Control": "no-cache"})

    async def _encoder(self) -> None:
        """The newest frame, drawn and encoded at most ``max_fps`` times a second while
        someone watches."""
        from vlcli.web.stream_image import stream_jpeg

        loop = asyncio.get_running_loop()
        period = 1.0 / self.max_fps
        shown_seq = -1
        failed = False
        while not self._closing:
            await asyncio.sleep(period)
            if self.stream_clients == 0:
                continue
            shown = self.view.shown()
            if shown is None or shown.seq == shown_seq:
                continue
            shown_seq = shown.seq
            try:
                jpeg = await loop.run_in_executor(self._pool, stream_jpeg, shown,
                                                  self.view.camera, self._axis_m,
                                                  self.max_width_px)
            except Exception as exc:  # noqa: BLE001 - the stream pauses, the flight goes on
                if not failed:
                    failed = True
                    self._note(f"the stream cannot draw frame {shown.frame.index}: "
                               f"{type(exc).__name__}: {exc}")
                continue
            self.images_encoded += 1
            async with self._cond:
                self._jpeg, self._jpeg_seq = jpeg, self._jpeg_seq + 1
                self._cond.notify_all()

    async def _next_image(self, last: int) -> tuple[bytes | None, int]:
        async with self._cond:
            try:
                await asyncio.wait_for(self._cond.wait_for(
                    lambda: self._jpeg_seq > last or self._closing), 1.0)
            except asyncio.TimeoutError:
                return None, last
        return self._jpeg, self._jpeg_seq

    async def _stream(self, request):
        from aiohttp import web

        resp = web.StreamResponse(headers={
            "Content-Type": f"multipart/x-mixed-replace; boundary={BOUNDARY}",
            "Cache-Control": "no-cache, no-store", "Pragma": "no-cache"})
        peer = request.remote or "?"
        self.stream_clients += 1
        sent = 0
        try:
            _small_send_buffer(request.transport)
            await resp.prepare(request)
            last = self._jpeg_seq - 1 if self._jpeg is not None else self._jpeg_seq
            while not self._closing:
                jpeg, seq = await self._next_image(last)
                if jpeg is None:
                    continue
                if sent:
                    self.images_skipped += max(0, seq - last - 1)
                last = seq
                transport = request.transport
                if transport is None or transport.is_closing():
                    raise ConnectionResetError("the connection closed")
                if transport.get_write_buffer_size() > MAX_BUFFERED_BYTES:
                    self.images_skipped += 1  # still sending the last one: skip this one
                    continue
                await resp.write(b"--" + BOUNDARY.encode() + b"\r\nContent-Type: image/jpeg\r\n"
                                 b"Content-Length: " + str(len(jpeg)).encode() + b"\r\n\r\n" +
                                 jpeg + b"\r\n")
                sent += 1
                self.images_sent += 1
        except (ConnectionError, asyncio.CancelledError, RuntimeError) as exc:
            if not self._closing:
                self._note(f"{peer} left the stream after {sent} images "
                           f"({type(exc).__name__})")
            if isinstance(exc, asyncio.CancelledError):
                raise
        finally:
            self.stream_clients -= 1
        return resp

    async def _abort(self, request):
        from aiohttp import web

        peer = request.remote or "?"
        token = request.headers.get("X-VL-Token")
        if token is None:
            try:
                form = await request.post()
                token = form.get("token") if form else None
                if token is None and request.content_type == "application/json":
                    body = await request.json()
                    token = body.get("token") if isinstance(body, dict) else None
            except Exception:  # noqa: BLE001 - an unreadable body has no token
                token = None
        if not isinstance(token, str) or not token:
            return self._refuse(peer, "no token")
        if not hmac.compare_digest(token.encode(), self.token.encode()):
            return self._refuse(peer, "wrong token")
        reason = f"ABORT from the web view ({peer})"
        why = self.on_abort(reason) if self.on_abort is not None else "no flight to abort"
        if why is not None:
            self._note(f"ABORT from {peer} not taken: {why}")
            return web.json_response({"aborted": False, "reason": why}, status=409)
        self._note(f"ABORT from {peer}: taken; vl stops commanding and holds")
        return web.json_response({"aborted": True, "reason": reason}, status=202)

    def _refuse(self, peer: str, why: str):
        from aiohttp import web

        self.refused += 1
        self._note(f"ABORT from {peer} refused: {why}; nothing was done")
        return web.json_response({"aborted": False, "reason": f"refused: {why}"}, status=403)


def _small_send_buffer(transport) -> None:
    """A small kernel send buffer for a stream: what a slow client cannot take waits in
    the server's (bounded) buffer, and the client is sent the newest image when it can take
    one, instead of seconds of old ones."""
    sock = None if transport is None else transport.get_extra_info("socket")
    if sock is not None:
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
        except OSError:
            pass


class _ServerLog(logging.Handler):
    """aiohttp's own warnings and errors (a request it could not handle) as one-line notes,
    never a traceback on the console."""

    def __init__(self, note: Callable[[str], None]):
        super().__init__(logging.WARNING)
        self.note = note

    def emit(self, record: logging.LogRecord) -> None:
        try:
            why = f": {record.exc_info[1]!r}" if record.exc_info else ""
            self.note(f"server: {record.getMessage()}{why}")
        except Exception:  # noqa: BLE001 - logging must not raise
            pass
