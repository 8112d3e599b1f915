"""The one way vl reads YAML (pad, camera, board, scenario and marker dictionary files, ``--set``
values): PyYAML's safe loader with YAML 1.2's floats, and every failure an :class:`InputError`
naming the file.

PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent: ``1e12``, ``1.5e3``
and ``2E-3`` would be read as text. The loader here reads them as numbers (YAML 1.2's core
schema), keeping 1.1's other forms (``1_000.5``, ``.inf``, ``.nan``)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from vlcli.errors import InputError

FLOAT = re.compile(r"""^(?:
     [-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)
FLOAT_TAG = "tag:yaml.org,2002:float"


class Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2's float resolver in place of 1.1's."""


Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
for _first in "-+0123456789.":
    Loader.yaml_implicit_resolvers.setdefault(_first, []).insert(0, (FLOAT_TAG, FLOAT))


def parse_yaml(text: str, source: str | None = None, *, strings: bool = False) -> Any:
    """The YAML document in ``text``; ``strings``: every scalar as text (YAML's base schema,
    for files whose values must keep their spelling, e.g. bit strings with leading zeros).
    An :class:`InputError` naming ``source`` (and the line) when it is no YAML or nests deeper
    than Python can follow."""
    try:
        return yaml.load(text, Loader=yaml.BaseLoader if strings else Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise InputError(f"invalid YAML{where}: {problem}", source=source) from None
    except RecursionError:
        raise InputError("invalid YAML: nested too deeply to read", source=source) from None
    except (ValueError, TypeError, OverflowError) as exc:  # a tagged or dated scalar, e.g.
        # 2026-13-45 or !!float abc, that its constructor refuses
        raise InputError(f"invalid YAML value: {exc}", source=source) from None


def load_yaml_file(path: str | Path, *, strings: bool = False) -> Any:
    """The YAML document in the file ``path`` (UTF-8), as :func:`parse_yaml` reads it; a file
    that is missing, unreadable or not text is an :class:`InputError` too."""
    return parse_yaml(read_text(path), str(path), strings=strings)


def read_text(path: str | Path) -> str:
    """A text file's content (UTF-8), or an :class:`InputError` saying why not."""
    source = str(path)
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", source=source) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", source=source) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not a text file (byte {exc.start} is not UTF-8)",
                         source=source) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=source) from None
