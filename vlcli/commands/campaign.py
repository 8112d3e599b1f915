"""``vl campaign``: thousands of seeded landings in lockstep simulation with your camera, pad
and mount, on this machine or a Dask cluster (docs/campaign.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

PANEL = "Conditions (a number, LO..HI drawn uniformly, or A,B,C one of them)"


def _cond(help: str):
    return typer.Option(help=help, show_default=False, rich_help_panel=PANEL)


def _opt(help: str):
    return typer.Option(help=help, show_default=False)


def campaign(
    file: Annotated[Optional[Path], typer.Argument(
        help="A campaign YAML (docs/campaign.md); options given here override it.",
        metavar="CAMPAIGN.yaml", show_default=False)] = None,
    trials: Annotated[Optional[int], _opt("Trials to fly (default 20); trial i flies on "
                                          "seed --seed + i.")] = None,
    seed: Annotated[Optional[int], _opt("The first trial's seed (default 1).")] = None,
    out: Annotated[Optional[Path], _opt("The campaign directory (default campaigns/<UTC "
                                        "time>/).")] = None,
    resume: Annotated[Optional[Path], _opt("Fly only what this campaign directory is missing "
                                           "(its own campaign; --trials may grow it).")] = None,
    scheduler: Annotated[Optional[str], _opt(
        "local:N (a Dask LocalCluster of N workers) or tcp://HOST:8786 (a running Dask "
        "cluster); default: a process pool on this machine.")] = None,
    workers: Annotated[Optional[int], _opt("Processes of the local pool (default: every "
                                           "core).")] = None,
    baseline: Annotated[Optional[str], _opt(
        "truth: fly each trial again, truth-fed, on the same seed (what the camera costs); "
        "none (default).")] = None,
    world: Annotated[Optional[str], _opt("ideal (default) or real: the imperfect world "
                                         "(docs/synth.md), sun or dusk per trial.")] = None,
    scenario: Annotated[Optional[str], _opt("Scenario YAML every trial starts from "
                                            "(docs/sim.md).")] = None,
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", show_default=False,
        help="Any scenario field, SECTION.FIELD=VALUE; repeatable.")] = None,
    camera: Annotated[Optional[str], _opt("Your camera: a calibration file or preset; the "
                                          "simulator renders with it and vl uses it.")] = None,
    pad: Annotated[Optional[str], _opt("Pad name or pad YAML file (default aruco-8).")] = None,
    mount: Annotated[Optional[str], _opt("Camera mount: ROLL,PITCH,YAW degrees "
                                         "[,FORWARD,RIGHT,DOWN metres].")] = None,
    strategy: Annotated[Optional[str], _opt("precland (default) or servo.")] = None,
    autopilot: Annotated[Optional[str], _opt("ardupilot (default) or px4.")] = None,
    detector: Annotated[Optional[str], _opt("Detector plugin (default aruco).")] = None,
    estimator: Annotated[Optional[str], _opt("Estimator plugin (default joint).")] = None,
    filter_: Annotated[Optional[str], typer.Option("--filter", show_default=False,
                                                   help="Filter plugin (default none).")] = None,
    miss_m: Annotated[Optional[float], _opt("A touchdown farther than this from the pad "
                                            "centre is a miss, m (default 0.10).")] = None,
    keep_worst: Annotated[Optional[int], _opt("Keep the logs of this many worst trials "
                                              "besides every failed one (default 3).")] = None,
    no_logs: Annotated[bool, typer.Option("--no-logs", help="Keep no flight logs (they are "
                                          "flown again, recorded, at the end).")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="The summary as one JSON line, "
                                          "last.")] = False,
    start_height_m: Annotated[Optional[str], _cond("Take-off height, m (default 3..8).")] = None,
    offset_m: Annotated[Optional[str], _cond("The pad's distance from the take-off point, m, "
                                             "at a random bearing (default 0..2).")] = None,
    wind_mps: Annotated[Optional[str], _cond("Wind, m/s (default 0..5).")] = None,
    wind_from_deg: Annotated[Optional[str], _cond("Where it blows from, compass degrees "
                                                  "(default 0..360).")] = None,
    gust_mps: Annotated[Optional[str], _cond("Gusts, standard deviation, m/s (default "
                                             "0..1.5).")] = None,
    latency_ms: Annotated[Optional[str], _cond("Link latency each way, ms.")] = None,
    packet_loss_percent: Annotated[Optional[str], _cond("Packets lost each way, %.")] = None,
    noise_sigma: Annotated[Optional[str], _cond("Camera read noise, grey levels.")] = None,
    blur_px: Annotated[Optional[str], _cond("Lens softness, Gaussian sigma, px.")] = None,
    exposure: Annotated[Optional[str], _cond("Gain on the light (0.5: a stop under).")] = None,
    motion_blur_ms: Annotated[Optional[str], _cond("Shutter open time (motion blur), "
                                                   "ms.")] = None,
) -> None:
    """Fly many seeded landings in lockstep simulation under drawn conditions and report how
    often vl lands within 5 / 10 cm, and where it fails."""
    given = {k: v for k, v in locals().items() if k not in (
        "file", "out", "resume", "scheduler", "workers", "no_logs", "as_json")}
    from vlcli.campaign.engines import parse_scheduler
    from vlcli.campaign.run import campaign_spec, default_out, run_campaign

    given["sets"] = given.pop("set_")
    given["filter"] = given.pop("filter_")
    spec = campaign_spec(file, given, resume=resume)
    start_engine = parse_scheduler(scheduler, workers)
    if resume is not None and out is not None:
        from vlcli.errors import InputError

        raise InputError("--resume DIR writes into DIR: leave out --out", field="--out")
    directory = resume if resume is not None else (out or default_out())
    progress = _Progress()
    try:
        summary = run_campaign(spec, directory, start_engine, resume=resume is not None,
                               logs=not no_logs, progress=progress)
    finally:
        progress.close()
    _print(summary)
    if as_json:
        typer.echo(json.dumps(summary, allow_nan=False))


class _Progress:
    """A rich progress bar on stderr: trials done, failures so far, time left."""

    def __init__(self):
        self.bar = None
        self.tasks = {}

    def __call__(self, p) -> None:
        if self.bar is None:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            from vlcli.commands.console import console

            self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                MofNCompleteColumn(), TextColumn("{task.fields[failed]}"),
                                TimeRemainingColumn(), console=console(stderr=True),
                                transient=True)
            self.bar.start()
        if p.phase not in self.tasks:
            label = "trials" if p.phase == "trials" else "logs (flown again, recorded)"
            self.tasks[p.phase] = self.bar.add_task(label, total=p.total, completed=p.done,
                                                    failed="")
        failed = f"{p.failed} failed" if p.phase == "trials" else ""
        self.bar.update(self.tasks[p.phase], completed=p.done, total=p.total, failed=failed)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def _print(summary: dict) -> None:
    from vlcli.campaign.report import COLUMNS, summary_rows
    from vlcli.commands.console import display_name, print_summary_table, say

    print_summary_table(f"{summary['flown']} trials on {summary['engine']} in "
                        f"{summary['wall_s']} s; {summary['failed']} failed (raised, not "
                        f"landed or beyond {summary['miss_m'] * 100:g} cm)", "flights",
                        COLUMNS, summary_rows(summary))
    for log in summary["logs"]:
        say(f"log kept: vl replay {display_name(Path(summary['out']) / log)}")
    say(f"report: {display_name(Path(summary['out']) / 'report.html')}")


def register(app: typer.Typer) -> None:
    app.command("campaign")(campaign)
