"""The project's own errors. The CLI turns these into one ``error: ...`` line and an exit code."""

from __future__ import annotations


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
    """Several problems found at once (a file validated completely before it is refused)."""

    def __init__(self, problems: list[str], *, source: str | None = None):
        self.problems = list(problems)
        prefix = f"{source}: " if source else ""
        if len(self.problems) == 1:
            text = prefix + self.problems[0]
        else:
            text = f"{prefix}{len(self.problems)} problems: " + "; ".join(self.problems)
        VlError.__init__(self, text)
        self.source = source
        self.field = None


class PluginError(VlError):
    """A plugin failed at use time: it raised, or returned what its hook does not allow. The
    message names the plugin and what it returned (vlcli.plugin_calls)."""


class InternalError(VlError):
    """An unexpected exception ended a run; the message names it (and where it came from)."""
