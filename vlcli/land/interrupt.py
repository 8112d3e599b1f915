"""Ctrl-C (SIGINT) and SIGTERM during ``vl land``: what a pilot's abort does, then exit.

While vl may be commanding the vehicle (inside :func:`flight`), the first signal is only noted;
the landing loop picks it up at its next tick (:func:`check`, also called by every wait), so it
never lands in the middle of a MAVLink write or a lock. The runner then stops commanding, puts
the vehicle in a hold (vlcli.land.stop), says so, records it and raises :class:`Interrupted`
(exit 128 + the signal: 130 for SIGINT, 143 for SIGTERM). Outside a flight (connecting, before
anything is commanded) the first signal raises at once. A second signal exits at once.

An abort asked for from another thread (the web view's ABORT, :func:`request_abort`) is taken
the same way at the loop's next tick, as :class:`Aborted` (exit 1): the same hold.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading

from vlcli.errors import VlError

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(VlError):
    """The run was stopped by a signal; the exit status is 128 + its number."""

    def __init__(self, signum: int, message: str = ""):
        self.signum = signum
        self.exit_code = 128 + signum
        super().__init__(message or f"stopped by {signal_name(signum)}")


class Aborted(VlError):
    """The run was aborted on request (the web view's ABORT): the pilot's abort, a hold."""

    exit_code = 1


def signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class _State:
    installed = False
    deferring = False  # inside a flight: note the first signal, the loop acts on it
    pending: int | None = None
    taken = False  # the pending signal was handed to the loop (a second one exits at once)
    abort: str | None = None  # an abort asked for from another thread, with its reason
    abort_taken = False


_state = _State()


def _handle(signum, _frame) -> None:
    s = _state
    if s.pending is not None:
        os.write(2, f"\n{signal_name(signum)} again: exiting at once\n".encode())
        os._exit(128 + signum)
    s.pending = signum
    if not s.deferring:
        s.taken = True
        raise Interrupted(signum)


@contextlib.contextmanager
def handlers():
    """SIGINT and SIGTERM handled as above for the duration (main thread only; elsewhere, as
    in a library call from a worker thread, nothing changes)."""
    if threading.current_thread() is not threading.main_thread() or _state.installed:
        yield
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    _state.installed, _state.pending, _state.taken = True, None, False
    try:
        for s in SIGNALS:
            signal.signal(s, _handle)
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _state.installed, _state.deferring, _state.pending, _state.taken = \
            False, False, None, False


@contextlib.contextmanager
def flight():
    """While vl may command the vehicle: a signal is noted, not raised (see :func:`check`)."""
    before = _state.deferring
    if not before:
        _state.abort, _state.abort_taken = None, False
    _state.deferring = True
    try:
        yield
    finally:
        _state.deferring = before
        if not before:
            _state.abort, _state.abort_taken = None, False


def check() -> None:
    """Raises :class:`Interrupted` once for a signal noted during the flight."""
    s = _state
    if s.pending is not None and not s.taken:
        s.taken = True
        raise Interrupted(s.pending)
    if s.abort is not None and not s.abort_taken:
        s.abort_taken = True
        raise Aborted(s.abort)


def request_abort(reason: str) -> str | None:
    """Asks the flight to stop as a pilot's abort does, at the loop's next tick (from any
    thread). Returns None when taken, else why not (nothing is flying, or it is stopping)."""
    s = _state
    if not s.deferring:
        return "vl is not flying: nothing to abort"
    if s.abort is not None or s.taken:
        return "vl is already stopping"
    s.abort = reason
    return None
