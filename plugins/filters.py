"""Built-in plugin: the target filters ``kf`` (Kalman: vision + attitude + rangefinder) and
``none`` (the latest measurement, unfiltered), docs/filters.md. Each factory is called as
``factory(config)``, config a ``vlcli.filtering.FilterConfig``, a mapping of its fields or None."""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def kf(config=None):
    from vlcli.filtering.kf import KalmanTargetFilter

    return KalmanTargetFilter(config)


def none(config=None):
    from vlcli.filtering.latest import LatestMeasurement

    return LatestMeasurement(config)


@hookimpl
def register_filters(register):
    register("kf", kf)
    register("none", none)
