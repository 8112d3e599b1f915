"""``vl survey-pad``: the pad as built, from photos of it taken with a calibrated camera
(docs/survey-pad.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer


def survey_pad(
    images: Annotated[list[str], typer.Argument(
        metavar="PHOTO", help="Photos of the assembled pad (files, folders, quoted globs), "
                              "at least 3; 6 or more from different sides, every marker whole "
                              "in at least 2.", show_default=False)],
    pad: Annotated[str, typer.Option(
        help="The pad file it was printed from (or a built-in pad name).")] = "aruco-8",
    camera: Annotated[str, typer.Option(
        help="Camera file (ROS or OpenCV YAML) of the camera that took the photos, or a "
             "preset.", show_default=False)] = ...,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="The surveyed pad file to write (default: PAD-surveyed.yaml).",
        show_default=False)] = None,
    page: Annotated[str, typer.Option(
        help="The paper it was printed on, as given to vl make-pad: says which marker lies on "
             "which sheet.")] = "a4",
    margin_mm: Annotated[Optional[float], typer.Option(
        help="vl make-pad's --margin-mm, if it was given (default 10).",
        show_default=False)] = None,
    overlap_mm: Annotated[Optional[float], typer.Option(
        help="vl make-pad's --overlap-mm, if it was given (default 15).",
        show_default=False)] = None,
    tolerance_mm: Annotated[float, typer.Option(
        help="A marker this close to where the pad file puts it is fine, mm.")] = 1.0,
    reference_marker: Annotated[Optional[int], typer.Option(
        help="Hold this marker (and those nested in it) where the pad file puts it, instead "
             "of the whole pad's mean position and turn.", show_default=False)] = None,
    fit_scale: Annotated[bool, typer.Option(
        "--fit-scale", help="Also fit each marker's printed size (the pad's mean size stays "
                            "the file's).")] = False,
    as_json: Annotated[bool, typer.Option(
        "--json", help="One JSON object (docs/survey-pad.md).")] = False,
) -> None:
    """Survey the assembled pad: every marker's position and turn from photos (a bundle
    adjustment), written as a corrected pad file, with a verdict on which sheet to fix."""
    from vlcli.survey.run import survey_pad as core

    with _Progress(enabled=not as_json) as progress:
        result = core(images, pad=pad, camera=camera, output=output, page=page,
                      margin_mm=margin_mm, overlap_mm=overlap_mm, tolerance_mm=tolerance_mm,
                      reference_marker=reference_marker, fit_scale=fit_scale,
                      progress=progress)
    if as_json:
        typer.echo(json.dumps(result.to_json(), indent=2))
        return
    _show(result)


def _show(result) -> None:
    from vlcli.commands.console import display_name, print_table, say, table

    for note in result.notes:
        say(f"note: {note}", stderr=True)
    t = table(f"vl survey-pad: pad {result.pad.name}, {len(result.section['photos'])} photos, "
              f"{result.adjustment.rms_px:.2f} px RMS",
              caption=f"displacement of each marker's centre from the pad file (gauge: "
                      f"{result.adjustment.gauge}); sigma from the fit")
    for name in ("marker", "dx mm", "dy mm", "off mm", "sigma mm", "turn deg", "photos",
                 "sheet"):
        t.add_column(name, justify="left" if name in ("marker", "sheet") else "right")
    for m in result.markers:
        dx, dy = m.displacement_m * 1000
        sheets = " + ".join(str(s.number) for s, _ in m.sheets)
        t.add_row(str(m.marker.id), f"{dx:+.2f}", f"{dy:+.2f}", f"{m.offset_m * 1000:.2f}",
                  f"{m.offset_sigma_m * 1000:.2f}", f"{_deg(m.turn_rad):+.3f}", str(m.photos),
                  sheets)
    print_table(t)
    say(result.verdict.text)
    say(f"wrote {display_name(result.output)}: the pad as built; use it with --pad "
        f"{display_name(result.output)}")


def _deg(rad: float) -> float:
    import math

    return math.degrees(rad)


class _Progress:
    """A rich progress bar on stderr (a terminal's: not into a log): the photos read and
    searched, then the adjustment."""

    def __init__(self, enabled: bool) -> None:
        self.enabled, self.progress, self.tasks = enabled, None, {}

    def __enter__(self) -> _Progress:
        return self

    def __call__(self, what: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.progress is None:
            from rich.progress import Progress

            from vlcli.commands.console import console

            err = console(stderr=True)
            if not err.is_terminal:
                self.enabled = False
                return
            self.progress = Progress(console=err, transient=True)
            self.progress.start()
        if what not in self.tasks:
            self.tasks[what] = self.progress.add_task(what, total=total)
        self.progress.update(self.tasks[what], completed=done, total=total)

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.stop()


def register(app: typer.Typer) -> None:
    app.command("survey-pad")(survey_pad)
