"""``vl plugins``: what every loaded plugin provides."""

from __future__ import annotations

import json
from typing import Annotated

import typer


def plugins(
    as_json: Annotated[bool, typer.Option("--json", help="One JSON document for scripts.")] = False,
) -> None:
    """List every loaded plugin: what it registers, the package providing it and its version."""
    from vlcli import plugins as core

    registry = core.registry()
    rows = [{"name": r.name, "kind": r.kind, "plugin": r.plugin.name, "package": r.plugin.package,
             "version": r.plugin.version} for r in registry.all()]
    failed = [{"plugin": name, "error": reason} for name, reason in registry.failed]
    if as_json:
        typer.echo(json.dumps({"registered": rows, "failed": failed}, indent=2))
        return
    from vlcli.commands.console import print_table, table

    shown = table("vl plugins")
    for column in ("name", "kind", "plugin", "package", "version"):
        shown.add_column(column)
    for row in rows:
        shown.add_row(*(row[c] for c in ("name", "kind", "plugin", "package", "version")))
    print_table(shown)


def register(app: typer.Typer) -> None:
    app.command("plugins")(plugins)
