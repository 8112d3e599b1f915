"""Built-in plugin: the pose estimators ``ippe``, ``lmve``, ``joint``, ``area`` and ``planar``
(docs/estimators.md). Each factory is called as ``factory(pad, camera)``."""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def _lazy(module: str, cls: str):
    def factory(pad, camera, **kwargs):
        import importlib

        return getattr(importlib.import_module(module), cls)(pad, camera, **kwargs)

    factory.__doc__ = f"{module}.{cls}"
    return factory


@hookimpl
def register_estimators(register):
    register("ippe", _lazy("vlcli.estimation.ippe", "IppeEstimator"))
    register("lmve", _lazy("vlcli.estimation.lmve", "LmveEstimator"))
    register("joint", _lazy("vlcli.estimation.joint", "JointEstimator"))
    register("area", _lazy("vlcli.estimation.area", "AreaEstimator"))
    register("planar", _lazy("vlcli.estimation.planar_estimator", "PlanarEstimator"))
