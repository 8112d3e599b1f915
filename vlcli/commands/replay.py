"""``vl replay``: re-run a recorded flight through any plugins, and show it (docs/replay.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

OPT = dict(show_default=False)


def replay(
    log: Annotated[Path, typer.Argument(help="A vl land log directory, a video (with "
                                        "--telemetry), a folder of images with their times "
                                        "in their names, or a CSV of file,t_s.",
                                        show_default=False)],
    out: Annotated[Optional[Path], typer.Option(help="Write CSV, JSON lines, plots, the "
                                                "annotated video and report.html here.",
                                                **OPT)] = None,
    telemetry: Annotated[Optional[Path], typer.Option(
        help="The flight's MAVLink telemetry log (.tlog) or ArduPilot dataflash log (.bin).",
        **OPT)] = None,
    offset_s: Annotated[Optional[float], typer.Option(
        help="Vehicle clock minus video clock, s (default: found from the motion).", **OPT)
                        ] = None,
    pad: Annotated[Optional[str], typer.Option(help="Pad name or file (default: the log's; "
                                               "aruco-8 for a video).", **OPT)] = None,
    camera: Annotated[Optional[str], typer.Option(help="Camera file or preset (default: the "
                                                  "log's).", **OPT)] = None,
    mount: Annotated[Optional[str], typer.Option(
        help="Camera mount ROLL,PITCH,YAW degrees [,FORWARD,RIGHT,DOWN metres] (default: "
        "the log's; straight down).", **OPT)] = None,
    detector: Annotated[Optional[str], typer.Option(help="Detector plugin (default: the "
                                                    "flight's).", **OPT)] = None,
    tracking: Annotated[Optional[bool], typer.Option(
        "--tracking/--no-tracking", help="Search each frame where the frames before put the "
        "pad (as vl land --tracking does), or every frame whole (default: as the flight did; "
        "whole for videos and images).", show_default=False)] = None,
    estimator: Annotated[Optional[str], typer.Option(help="Estimator plugin.", **OPT)] = None,
    filter_: Annotated[Optional[str], typer.Option("--filter", help="Filter plugin.", **OPT)
                       ] = None,
    compare: Annotated[Optional[str], typer.Option(
        help="Several pipelines side by side: plugin names (joint,lmve,ippe) or "
        "DETECTOR/ESTIMATOR/FILTER, comma separated.", **OPT)] = None,
    jobs: Annotated[Optional[int], typer.Option(help="Worker processes (default: one per "
                                                "core).", min=1, **OPT)] = None,
    no_video: Annotated[bool, typer.Option("--no-video", help="Skip the annotated video.")
                        ] = False,
    summary_only: Annotated[bool, typer.Option("--summary", help="Print only the summary "
                                               "table.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as one JSON "
                                          "object.")] = False,
    serve: Annotated[Optional[str], typer.Option(
        help="Instead: play the recorded flight into the live web view at [HOST:]PORT (a "
        "port alone: 127.0.0.1), as vl land --web shows it; Ctrl-C stops.", **OPT)] = None,
    serve_speed: Annotated[float, typer.Option(
        help="--serve: recorded seconds played per second.")] = 1.0,
) -> None:
    """Re-run a recorded flight through the landing pipeline with any plugins; plots, an
    annotated video and report.html in --out."""
    if serve is not None:
        from vlcli.web.playback import serve_log

        try:
            serve_log(log, serve, speed=serve_speed,
                      notice=lambda line: typer.echo(line, err=True))
        except KeyboardInterrupt:
            typer.echo("web view: stopped", err=True)
        return
    from vlcli.land.request import parse_mount
    from vlcli.replay.session import ReplayOptions, run_replay

    options = ReplayOptions(
        out=out, telemetry=telemetry, offset_s=offset_s, pad=pad, camera=camera,
        mount=None if mount is None else parse_mount(mount), detector=detector,
        estimator=estimator, filter=filter_,
        compare=tuple(c for c in (compare or "").split(",") if c.strip()), jobs=jobs,
        video=not no_video, tracking=tracking)
    progress = None if (as_json or summary_only) else _Progress()
    try:
        summary = run_replay(log, options, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    if as_json:
        from vlcli.land.jsonable import to_json

        typer.echo(json.dumps(to_json(summary), allow_nan=False))  # NaN as null: strict JSON
        return
    _print(summary, summary_only)


class _Progress:
    """A rich progress bar on stderr, started at the first report."""

    def __init__(self):
        self.bar = None
        self.task = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            from vlcli.commands.console import console

            self.bar = Progress(TextColumn("replaying"), BarColumn(), MofNCompleteColumn(),
                                TimeRemainingColumn(), console=console(stderr=True),
                                transient=True)
            self.bar.start()
            self.task = self.bar.add_task("replay", total=total)
        self.bar.update(self.task, completed=done, total=total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _print(summary: dict, summary_only: bool) -> None:
    from vlcli.commands.console import print_summary_table, say
    from vlcli.replay.report import COLUMNS, summary_rows

    if not summary_only:
        for line in summary["used"]:
            say(f"used: {line}")
        for line in summary["skipped"]:
            say(f"skipped: {line}")
    print_summary_table(f"{summary['frames']} frames, {summary['duration_s']} s, replayed in "
                        f"{summary['wall_s']} s ({summary['realtime_factor']}x real time); "
                        f"in-flight latency median {summary['latency_ms_median']} ms",
                        "pipeline", COLUMNS, summary_rows(summary))
    if not summary_only and summary.get("outputs"):
        say("wrote: " + ", ".join(sorted(summary["outputs"])))


def register(app: typer.Typer) -> None:
    app.command("replay")(replay)
