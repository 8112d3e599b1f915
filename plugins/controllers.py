"""Built-in plugin: the landing controllers ``precland`` (the autopilot lands on vl's
LANDING_TARGET) and ``servo`` (vl flies the landing with velocity setpoints); docs/land.md.
``factory(config)`` returns an object with ``step(state, telemetry) -> Command``.
"""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def make_precland(config=None):
    from vlcli.land.precland import PrecLandController

    return PrecLandController(config)


def make_servo(config=None):
    from vlcli.land.servo import ServoController

    return ServoController(config)


@hookimpl
def register_controllers(register):
    register("precland", make_precland)
    register("servo", make_servo)
