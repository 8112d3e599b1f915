"""Finding plugins: one fresh plugin manager per run, built-ins loaded exactly like third parties.

Plugins come from the ``vl`` entry-point group. The built-in ones (package ``vl_plugins``) are
declared in vl's own ``pyproject.toml`` under that group, so nothing distinguishes them from a
third-party package. A plugin that fails to import is reported and skipped.
"""

from __future__ import annotations

import importlib.metadata
import warnings
from dataclasses import dataclass, field
from typing import Any, Iterable

import pluggy

from vlcli import hookspecs
from vlcli.errors import InputError

ENTRY_POINT_GROUP = "vl"

# The hook names, each with the kind of thing it registers as users see it.
KINDS = {
    "pads": "pad",
    "detectors": "detector",
    "estimators": "estimator",
    "filters": "filter",
    "camera_sources": "camera source",
    "controllers": "controller",
}


class PluginLoadWarning(UserWarning):
    """A plugin could not be loaded and was skipped."""


@dataclass(frozen=True)
class PluginInfo:
    """Where a loaded plugin came from."""

    name: str
    package: str
    version: str


@dataclass(frozen=True)
class Registered:
    """One thing a plugin registered."""

    name: str
    kind: str
    factory: Any
    plugin: PluginInfo


@dataclass
class Registry:
    """Everything every loaded plugin registered, by hook."""

    items: dict[str, dict[str, Registered]] = field(default_factory=dict)
    plugins: list[PluginInfo] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)

    def names(self, hook: str) -> list[str]:
        return sorted(self.items.get(hook, {}))

    def get(self, hook: str, name: str, option: str | None = None) -> Registered:
        """The plugin ``name`` of ``hook``; an unknown one is an input error naming ``option``
        (the command-line option that asked for it) when given."""
        things = self.items.get(hook, {})
        if name not in things:
            known = ", ".join(sorted(things)) or "none"
            raise InputError(f"unknown {KINDS[hook]} {name!r} (known: {known})", field=option)
        return things[name]

    def all(self) -> Iterable[Registered]:
        for hook in KINDS:
            yield from sorted(self.items.get(hook, {}).values(), key=lambda r: r.name)


class PluginManager(pluggy.PluginManager):
    """A pluggy manager that also remembers where each plugin came from."""

    def __init__(self) -> None:
        super().__init__(ENTRY_POINT_GROUP)
        self.add_hookspecs(hookspecs)
        self.info: dict[str, PluginInfo] = {}
        self.failed: list[tuple[str, str]] = []

    def add(self, plugin: object, name: str, package: str = "local", version: str = "0") -> None:
        """Register an in-process plugin object (tests, scripts)."""
        self.register(plugin, name=name)
        self.check_pending()
        self.info[name] = PluginInfo(name=name, package=package, version=version)


def get_plugin_manager(entry_points: Iterable[Any] | None = None) -> PluginManager:
    """A new plugin manager with every importable ``vl`` plugin registered.

    ``entry_points`` defaults to the installed ``vl`` entry-point group; tests pass their own.
    """
    pm = PluginManager()
    if entry_points is None:
        entry_points = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    for ep in entry_points:
        if pm.has_plugin(ep.name):
            continue
        try:
            module = ep.load()
        except Exception as exc:  # a broken plugin must never take the CLI down
            reason = f"{type(exc).__name__}: {exc}"
            pm.failed.append((ep.name, reason))
            warnings.warn(f"plugin {ep.name!r} failed to load and was skipped ({reason})",
                          PluginLoadWarning, stacklevel=2)
            continue
        try:
            pm.register(module, name=ep.name)
            pm.check_pending()  # a misspelled hook name fails loudly here
        except pluggy.PluginValidationError as exc:
            pm.unregister(name=ep.name)
            pm.failed.append((ep.name, str(exc)))
            warnings.warn(f"plugin {ep.name!r} was skipped: {exc}", PluginLoadWarning, stacklevel=2)
            continue
        dist = getattr(ep, "dist", None)
        pm.info[ep.name] = PluginInfo(
            name=ep.name,
            package=dist.metadata["Name"] if dist is not None else ep.value.split(".")[0],
            version=dist.version if dist is not None else "unknown",
        )
    return pm


def collect(pm: PluginManager) -> Registry:
    """Call every ``register_*`` hook once and gather what was registered, by plugin."""
    registry = Registry(failed=list(pm.failed))
    infos = pm.info
    registry.plugins = [infos[n] for n in sorted(infos)]
    for hook_name in KINDS:
        caller = getattr(pm.hook, f"register_{hook_name}")
        things: dict[str, Registered] = {}
        # Later-registered plugins run first in pluggy; walk them oldest first so that a
        # third-party plugin registering an existing name overrides the built-in.
        for impl in caller.get_hookimpls():
            plugin_name = pm.get_name(impl.plugin) or "?"
            info = infos.get(plugin_name, PluginInfo(plugin_name, "?", "?"))

            def register(name: str, factory: Any, _info: PluginInfo = info) -> None:
                things[name] = Registered(name, KINDS[hook_name], factory, _info)

            staged = dict(things)
            try:
                impl.function(register=register)
            except Exception as exc:  # a broken plugin must never take the CLI down
                things.clear()
                things.update(staged)
                reason = f"register_{hook_name} raised {type(exc).__name__}: {exc}"
                registry.failed.append((plugin_name, reason))
                warnings.warn(f"plugin {plugin_name!r}: {reason}; its {hook_name} were skipped",
                              PluginLoadWarning, stacklevel=2)
        registry.items[hook_name] = things
    return registry


_registry: Registry | None = None


def registry() -> Registry:
    """The registry for this process (one plugin manager per run)."""
    global _registry
    if _registry is None:
        _registry = collect(get_plugin_manager())
    return _registry


def reset() -> None:
    """Forget the loaded plugins; the next :func:`registry` call loads them afresh."""
    global _registry
    _registry = None
