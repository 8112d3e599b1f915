"""The ``vl`` command: options in, one call into the core, output out.

This is the one place that turns vl's own errors into ``error: ...`` and an exit code.
"""

from __future__ import annotations

import sys
import warnings

import typer
from typer.core import TyperGroup

from vlcli import __version__, plugins
from vlcli.errors import VlError


def report_error(message: str) -> None:
    typer.echo(f"error: {message}", err=True)


class VlGroup(TyperGroup):
    """Runs a command; a :class:`VlError` becomes one ``error:`` line and its exit status."""

    def invoke(self, ctx: typer.Context):
        plugins.reset()  # a fresh plugin manager per run
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = _show_warning
            try:
                return super().invoke(ctx)
            except VlError as exc:
                report_error(str(exc))
                ctx.exit(exc.exit_code)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    typer.echo(f"warning: {message}", err=True)


app = typer.Typer(
    cls=VlGroup,
    name="vl",
    help="Vision-based precision landing and self-positioning for Pixhawk multirotors.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"vl {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """Vision-based precision landing and self-positioning for Pixhawk multirotors."""


def _register_commands() -> None:
    from vlcli.commands import plugins_cmd

    plugins_cmd.register(app)
    for name in ("make_pad", "locate", "calibrate", "sim", "land", "replay"):
        try:
            module = __import__(f"vlcli.commands.{name}", fromlist=["register"])
        except ModuleNotFoundError as exc:
            if exc.name != f"vlcli.commands.{name}":
                raise
            continue
        module.register(app)


_register_commands()


def main() -> None:
    # Typer exits with click's usage status (2) on bad options already.
    sys.exit(app())
