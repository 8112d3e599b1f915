"""The web view as a run uses it: the :class:`~vlcli.web.view.LiveView` sink, its server
started, what it says at start-up, and its notes said on the console and in the flight log
(``web.jsonl``)."""

from __future__ import annotations

from collections.abc import Callable

from vlcli.land import interrupt
from vlcli.web.server import WebServer
from vlcli.web.view import LiveView


class LiveWeb:
    """A started web view: ``view`` goes among the run's sinks; :meth:`close` after it."""

    def __init__(self, view: LiveView, server: WebServer):
        self.view = view
        self.server = server
        self._recorder = None

    def log_to(self, recorder) -> None:
        """The server's notes from now on also in ``recorder``'s ``web`` stream."""
        self._recorder = recorder

    def note(self, text: str) -> None:
        recorder = self._recorder
        if recorder is not None:
            recorder.record("web", self.view.t_s, {"note": text})

    def said(self) -> str:
        """The run's event for the view (the token is said on the console only)."""
        s = self.server
        control = "ABORT control on, with the token said on the console" if s.control \
            else "read-only"
        where = "" if s.local_only else (f"; listening on {s.host}: anyone who can reach this "
                                         "machine can watch")
        return f"web view at {s.url} ({control}){where}"

    def close(self) -> None:
        self.server.close()


def live_view(bind: str, pad, camera, *, control: bool = False,
              notice: Callable[[str], None] | None = None, option: str = "--web",
              on_abort: Callable[[str], str | None] | None = interrupt.request_abort,
              max_fps: float = 10.0) -> LiveWeb:
    """Binds ``bind`` ([HOST:]PORT; an InputError line if it cannot) and serves a new view.
    With ``control``, ``POST /abort`` with the token calls ``on_abort`` (the pilot's abort)."""
    say = notice or (lambda line: None)
    view = LiveView(pad, camera)
    web: list[LiveWeb] = []

    def note(text: str) -> None:
        say(f"web: {text}")
        if web:
            web[0].note(text)

    server = WebServer(view, bind, option=option, control=control,
                       on_abort=on_abort if control else None, notice=note, max_fps=max_fps)
    live = LiveWeb(view, server.start())
    web.append(live)
    say(f"web view: {server.url}" + ("" if server.local_only else
                                     f" (listening on {server.host})"))
    if control:
        say(f"web view: ABORT token {server.token} (the page asks for it; or curl -X POST "
            f"-H 'X-VL-Token: {server.token}' {server.url}abort)")
    return live
