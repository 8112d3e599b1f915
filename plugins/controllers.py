"""Built-in plugin: the landing controller ``precland`` (ArduPilot lands on vl's LANDING_TARGET;
docs/land.md). ``factory(config)`` returns an object with ``step(state, telemetry) -> Command``.
"""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def make_precland(config=None):
    from vlcli.land.precland import PrecLandController

    return PrecLandController(config)


@hookimpl
def register_controllers(register):
    register("precland", make_precland)
