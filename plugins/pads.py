"""Built-in pads: every YAML file shipped in the ``vl_pads`` package."""

from __future__ import annotations

from functools import partial
from importlib import resources

from vlcli.hookspecs import hookimpl


def _load(name: str):
    from vlcli.pad.file import load_pad_file

    with resources.as_file(resources.files("vl_pads") / f"{name}.yaml") as path:
        return load_pad_file(path)


@hookimpl
def register_pads(register):
    for entry in sorted(resources.files("vl_pads").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            name = entry.name.removesuffix(".yaml")
            register(name, partial(_load, name))
