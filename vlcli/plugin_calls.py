"""Calling a plugin's per-frame methods so that a failure names the plugin.

A plugin that raises (anything but vl's own errors, which already say why) or returns what its
hook does not allow (vlcli/hookspecs.py) becomes one :class:`vlcli.errors.PluginError` line:
``detector plugin 'mine': detect() returned None, not a list of Detection``.
"""

from __future__ import annotations

from typing import Any, Callable

from vlcli.errors import PluginError, VlError


def call(kind: str, name: str | None, method: str, fn: Callable, *args, **kwargs) -> Any:
    """``fn(*args, **kwargs)``; an exception from it becomes a :class:`PluginError`."""
    try:
        return fn(*args, **kwargs)
    except VlError:
        raise
    except Exception as exc:
        raise PluginError(f"{_who(kind, name)}: {method}() raised {type(exc).__name__}: "
                          f"{exc}") from exc


def wrong(kind: str, name: str | None, method: str, value: Any, expected: str) -> PluginError:
    """The error for a plugin whose ``method`` returned ``value`` instead of ``expected``."""
    return PluginError(f"{_who(kind, name)}: {method}() returned {shown(value)}, not "
                       f"{expected}")


def shown(value: Any) -> str:
    if value is None:
        return "None"
    text = repr(value)
    text = text if len(text) <= 60 else text[:57] + "..."
    return f"a {type(value).__name__} ({text})"


def _who(kind: str, name: str | None) -> str:
    return f"{kind} plugin {name!r}" if name else f"{kind} plugin"
