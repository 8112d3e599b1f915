"""The project's own errors. The CLI turns these into one ``error: ...`` line and an exit code."""

from __future__ import annotations

import math


class VlError(Exception):
    """Something vl cannot do; the message is shown to the user as it is."""

    exit_code = 1


class InputError(VlError):
    """Bad input from the user: a file, a field or a value. Exit status 2."""

    exit_code = 2

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        where = ": ".join(part for part in (source, field) if part)
        super().__init__(f"{where}: {message}" if where else message)
        self.source = source
        self.field = field


class InputErrors(InputError):
    """Several problems found at once (a file validated completely before it is refused); the
    message names the first ``SHOWN`` and counts the rest."""

    SHOWN = 20

    def __init__(self, problems: list[str], *, source: str | None = None):
        self.problems = list(problems)
        prefix = f"{source}: " if source else ""
        if len(self.problems) == 1:
            text = prefix + self.problems[0]
        else:
            shown = self.problems[:self.SHOWN]
            more = len(self.problems) - len(shown)
            text = (f"{prefix}{len(self.problems)} problems: " + "; ".join(shown)
                    + (f"; and {more} more" if more else ""))
        VlError.__init__(self, text)
        self.source = source
        self.field = None


def check_number(value: float, *, field: str, lo: float | None = None, hi: float | None = None,
                 above: bool = False, hint: str = "", source: str | None = None) -> float:
    """``value`` if it is a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``above``), else
    one :class:`InputError` naming ``field`` and the value; ``hint`` (how to go further) is
    added to an out-of-range message."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{value!r} is not a finite number", source=source, field=field)
    low_ok = lo is None or (value > lo if above else value >= lo)
    if low_ok and (hi is None or value <= hi):
        return value
    left = "(" if above or lo is None else "["
    low = -math.inf if lo is None else lo
    high = math.inf if hi is None else hi
    tail = f" ({hint})" if hint and hi is not None and value > hi else ""
    raise InputError(f"{value:g} is out of range {left}{low:g}, {high:g}]{tail}", source=source,
                     field=field)


class PluginError(VlError):
    """A plugin failed at use time: it raised, or returned what its hook does not allow. The
    message names the plugin and what it returned (vlcli.plugin_calls)."""


class InternalError(VlError):
    """An unexpected exception ended a run; the message names it (and where it came from)."""
