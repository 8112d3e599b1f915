"""Built-in plugin: the pass-through filter ``none`` (each accepted pose as it is).
``factory(config)``; ``config`` may hold ``stale_after_s``."""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def make_none_filter(config=None):
    from vlcli.land.target import PassThroughFilter

    return PassThroughFilter(config)


@hookimpl
def register_filters(register):
    register("none", make_none_filter)
