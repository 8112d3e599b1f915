"""Finding a pad by what the user typed: a registered pad name or a YAML file path."""

from __future__ import annotations

from pathlib import Path

from vlcli import plugins
from vlcli.errors import InputError
from vlcli.pad import Pad


def resolve_pad(spec: str, registry: plugins.Registry | None = None) -> Pad:
    """The pad named ``spec`` (see ``vl plugins``) or read from the YAML file ``spec``."""
    from vlcli.pad.file import load_pad_file

    registry = registry or plugins.registry()
    path = Path(spec)
    if spec in registry.names("pads") and not path.is_file():
        from vlcli.plugin_calls import call, wrong

        pad = call("pad", spec, "factory", registry.get("pads", spec).factory)
        if not isinstance(pad, Pad):
            raise wrong("pad", spec, "factory", pad, "a Pad")
        return pad
    if path.suffix.lower() in (".yaml", ".yml") or path.exists():
        return load_pad_file(path)
    known = ", ".join(registry.names("pads")) or "none"
    raise InputError(f"unknown pad {spec!r}: not a built-in pad ({known}) nor a YAML file")
