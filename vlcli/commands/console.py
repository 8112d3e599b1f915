"""The one console helper every command prints through (rich lives here, never in the core).

- Text is text, never rich markup: a file named ``a[/b].png`` or ``[left].jpg`` prints as it is.
  Styles are given explicitly (:func:`styled`).
- File names are shown relative to the working directory when they lie under it
  (:func:`display_name`); JSON output keeps them as given.
- No table cuts a name: written to a file or a pipe, a table is printed as wide as it needs (at
  least 80 columns), so every row reads whole; on a terminal, name columns fold onto a second
  line instead of ending in an ellipsis.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

PIPE_WIDTH = 80  # columns for text written to a file or a pipe, unless a table needs more
_FRAME = re.compile(r"^(.+)(#\d+)$")


def console(*, stderr: bool = False, width: int | None = None):
    """A rich Console that prints text as text (no markup, no highlighting, no emoji)."""
    from rich.console import Console

    return Console(stderr=stderr, markup=False, highlight=False, emoji=False, width=width,
                   soft_wrap=False)


def display_name(name: str | os.PathLike) -> str:
    """``name`` as a person reads it: relative to the working directory when under it.

    A video frame's name (``video.mp4#12``) keeps its frame number."""
    text = os.fspath(name)
    match = _FRAME.match(text)
    base, frame = (match.group(1), match.group(2)) if match and not os.path.exists(text) \
        else (text, "")
    path = Path(base)
    if path.is_absolute():
        for root, p in ((Path.cwd(), path), (Path.cwd().resolve(), path.resolve())):
            try:
                relative = p.relative_to(root)
            except ValueError:
                continue
            base = str(relative) if str(relative) != "." else base
            break
    return base + frame


def styled(*parts):
    """Text from ``(text, style)`` pairs and plain strings: ``styled(("rejected", "red"), ": x")``."""
    from rich.text import Text

    return Text.assemble(*parts)


def table(title: str | None = None, **options):
    """A rich Table whose title and cells are text, not markup."""
    from rich.table import Table

    return Table(title=None if title is None else styled(title), **options)


def name_column(t, header: str, **options) -> None:
    """Add a column of file names: never cut (folded on a narrow terminal)."""
    t.add_column(header, overflow="fold", **options)


def print_table(t, *, stderr: bool = False) -> None:
    """Print ``t`` whole: to a file or pipe as wide as it needs, to a terminal at its width."""
    from rich.measure import Measurement

    out = console(stderr=stderr)
    if not out.is_terminal:
        needed = Measurement.get(out, out.options.update(width=1_000_000), t).maximum
        out = console(stderr=stderr, width=max(PIPE_WIDTH, needed))
    out.print(t)


def print_summary_table(title: str, first: str, columns, rows) -> None:
    """A summary table of report.html's cells (``vlcli.replay.report.summary_rows``): one row
    per label, ``first`` heading the labels, ``columns`` ((key, name), ...) the rest."""
    import html

    t = table(title)
    name_column(t, first)
    for _, name in columns:
        t.add_column(name, justify="right")
    for label, cells in rows:
        t.add_row(label, *[html.unescape(c) for c in cells])
    print_table(t)


def say(*parts, stderr: bool = False) -> None:
    """Print one line of text (and styled parts) as it is."""
    console(stderr=stderr, width=1_000_000).print(styled(*parts))
