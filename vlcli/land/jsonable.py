"""Dataclasses with numpy arrays to JSON and back: the one encoder the log, ``--json`` and the
recorder share (docs/logs.md).

:func:`to_json` turns a value into plain JSON types: a dataclass becomes an object of its fields
with ``"_type"`` naming the class, a numpy array nested lists, a tuple a list, mapping keys
strings, and a number that is not finite (NaN, infinity) ``null``, so every line is strict JSON
that any parser reads. :func:`from_json` undoes it for the dataclasses it is given: fields
annotated as arrays come back as float arrays (``null`` as NaN), tuples as tuples.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import typing
from functools import lru_cache
from typing import Any, Iterable

import numpy as np

TYPE_KEY = "_type"


def to_json(value: Any) -> Any:
    """``value`` as JSON-ready Python (dicts, lists, str, int, float, bool, None).

    Raises TypeError for anything it does not know (a bug to fix, not data to guess at)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            return np.where(np.isfinite(value), value, None).tolist()
        if value.dtype.kind in "biuf":
            return value.tolist()
        return [to_json(v) for v in value.tolist()]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {TYPE_KEY: type(value).__name__}
        for f in dataclasses.fields(value):
            out[f.name] = to_json(getattr(value, f.name))
        return out
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # other numpy scalars
        return to_json(value.item())
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def dumps(value: Any) -> str:
    """One compact line of strict JSON (no NaN tokens, no newlines)."""
    return json.dumps(to_json(value), separators=(",", ":"), allow_nan=False)


def known_types() -> dict[str, type]:
    """The dataclasses :func:`from_json` rebuilds by default: the pipeline's types, the
    landing loop's events and the link's telemetry records (whatever those modules define
    when called, so new types join)."""
    modules = ["vlcli.types", "vlcli.land.events", "vlcli.mavlink.telemetry"]
    found: dict[str, type] = {}
    for name in modules:
        module = sys.modules.get(name) or __import__(name, fromlist=["_"])
        for attr in vars(module).values():
            if isinstance(attr, type) and dataclasses.is_dataclass(attr) \
                    and attr.__module__ == module.__name__:
                found[attr.__name__] = attr
    return found


def from_json(value: Any, types: dict[str, type] | None = None) -> Any:
    """The inverse of :func:`to_json` for objects whose ``_type`` is in ``types`` (default
    :func:`known_types`); objects of other types, and objects that no longer fit their class
    (a field missing), stay dicts with their ``_type``; fields the class lacks are dropped."""
    return _decode(value, known_types() if types is None else types)


def _decode(value: Any, types: dict[str, type]) -> Any:
    if isinstance(value, list):
        return [_decode(v, types) for v in value]
    if not isinstance(value, dict):
        return value
    cls = types.get(value.get(TYPE_KEY)) if TYPE_KEY in value else None
    if cls is None:
        return {k: _decode(v, types) for k, v in value.items()}
    kinds = _field_kinds(cls)
    plain = {k: _decode(v, types) for k, v in value.items()}
    try:  # fields this version does not know are left out
        return cls(**{k: _convert(v, kinds[k]) for k, v in plain.items() if k in kinds})
    except (TypeError, ValueError):  # a field missing or malformed: the dict as it was
        return plain


def _convert(value: Any, kind: str) -> Any:
    if value is None:
        return None
    if kind == "array" and isinstance(value, list):
        return np.asarray(value, dtype=float)
    if kind == "tuple" and isinstance(value, list):
        return tuple(tuple(v) if isinstance(v, list) else v for v in value)
    return value


@lru_cache(maxsize=None)
def _field_kinds(cls: type) -> dict[str, str]:
    """Per init field of ``cls``: "array", "tuple" or "plain", from its annotations."""
    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # an annotation that does not resolve: decode what we can
        hints = {}
    kinds = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        kinds[f.name] = _kind(hints.get(f.name, f.type))
    return kinds


def _kind(hint: Any) -> str:
    for arg in _flatten(hint):
        if arg is np.ndarray or (isinstance(arg, str) and "ndarray" in arg):
            return "array"
        if arg is tuple or typing.get_origin(arg) is tuple:
            return "tuple"
    return "plain"


def _flatten(hint: Any) -> Iterable[Any]:
    origin = typing.get_origin(hint)
    if origin is typing.Union or type(hint).__name__ == "UnionType":
        for arg in typing.get_args(hint):
            yield from _flatten(arg)
    else:
        yield hint
