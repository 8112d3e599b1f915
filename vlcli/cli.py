"""The ``vl`` command: options in, one call into the core, output out.

This is the one place that turns vl's own errors into ``error: ...`` and an exit code.
"""

from __future__ import annotations

import os
import sys
import warnings

import typer
from typer.core import TyperGroup
from typer.exceptions import TyperException

from vlcli import __version__, plugins
from vlcli.errors import VlError


def _quiet_native_logs() -> None:
    """OpenCV's own log (libpng's "IHDR chunk shall be first") and FFmpeg's ("moov atom not
    found") go straight to the terminal, before vl's one ``error:`` line that says the same in
    its words. Off unless the environment asks for them (``OPENCV_LOG_LEVEL=WARNING``,
    ``OPENCV_FFMPEG_LOGLEVEL=24``); read by OpenCV when it loads, so set before anything
    imports cv2."""
    os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET


_quiet_native_logs()


def report_error(message: str) -> None:
    typer.echo(f"error: {message}", err=True)


def usage_error_line(exc: TyperException, command: str = "vl") -> str:
    """Typer's (click's) own usage error as one line: what is wrong, where to read more."""
    message = getattr(exc, "message", None) or str(exc)
    message = " ".join(message.replace("Value error, ", "").split()).rstrip(".")
    message = message.replace("Input should be", "must be")
    message = message[:1].lower() + message[1:]
    hint = getattr(exc, "param_hint", None)
    param = getattr(exc, "param", None)
    if hint is None and param is not None:
        hint = param.get_error_hint()
    if isinstance(hint, (list, tuple)):
        hint = " / ".join(hint)
    if hint:
        hint = hint.replace("'", "")
        missing = type(exc).__name__ == "MissingParameter"
        message = f"missing {hint}" if missing else f"{hint}: {message}"
    ctx = getattr(exc, "ctx", None)
    command = ctx.command_path if ctx is not None else command
    return f"{message} (see {command} --help)"


class VlGroup(TyperGroup):
    """Runs a command; a :class:`VlError` or a usage error (a bad option value, a missing
    argument, an unknown option) becomes one ``error:`` line and its exit status."""

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except TyperException as exc:
            _usage_exit(exc)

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
            except TyperException as exc:
                sub = ctx.invoked_subcommand
                _usage_exit(exc, f"{ctx.command_path} {sub}" if sub else ctx.command_path)


def _usage_exit(exc: TyperException, command: str = "vl"):
    if type(exc).__name__ == "NoArgsIsHelpError" or not hasattr(exc, "format_message"):
        raise exc
    report_error(usage_error_line(exc, command))
    raise typer.Exit(2)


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
    for name in ("make_pad", "locate", "calibrate", "sim", "land", "replay", "survey_pad", "campaign"):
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
