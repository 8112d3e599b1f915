"""``vl make-pad``: print a landing pad or a calibration board at exact scale."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

LARGE_RASTER_PX = 20_000_000  # show a progress bar above this


def make_pad(
    pad: Annotated[Optional[str], typer.Argument(
        help="A built-in pad name (see `vl plugins`) or a pad YAML file.",
        show_default=False)] = None,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="The PDF to write; the pad (or board) YAML is written beside it "
                               "(default: NAME.pdf).", show_default=False)] = None,
    page: Annotated[str, typer.Option(
        help="Paper: a4, letter, a3, a0 (a1, a2), WxHmm (e.g. 300x200mm), or fit: one page the "
             "size of the pad, for a plotter or print shop.")] = "a4",
    margin_mm: Annotated[Optional[float], typer.Option(
        help="Blank paper edge the printer cannot print on, mm (default 10).",
        show_default=False)] = None,
    overlap_mm: Annotated[Optional[float], typer.Option(
        help="Overlap between neighbouring sheets of a tiled print, mm (default 15).",
        show_default=False)] = None,
    png: Annotated[bool, typer.Option(
        "--png", help="Also write a PNG raster beside the PDF.")] = False,
    dpi: Annotated[Optional[int], typer.Option(
        help="PNG resolution, dots per inch (implies --png; default 300).",
        show_default=False)] = None,
    board: Annotated[Optional[str], typer.Option(
        help="Print a calibration board instead: charuco or chessboard.",
        show_default=False)] = None,
    squares: Annotated[Optional[str], typer.Option(
        help="Board squares across x down, counted as printed (e.g. 7x5).",
        show_default=False)] = None,
    square_size: Annotated[Optional[str], typer.Option(
        help="Board square edge, e.g. 30mm.", show_default=False)] = None,
    marker_size: Annotated[Optional[str], typer.Option(
        help="ChArUco marker edge, e.g. 22mm.", show_default=False)] = None,
    dictionary: Annotated[Optional[str], typer.Option(
        "--dict", help="ChArUco marker dictionary (default 6x6_250).", show_default=False)] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON summary for scripts.")] = False,
) -> None:
    """Write a pad (or calibration board) as a vector PDF at exact scale, tiled across sheets
    when it is larger than the page, with its YAML file beside it."""
    from vlcli.pad.make import make_pad as core

    with _ProgressBar(enabled=not as_json) as bar:
        made = core(output, pad=pad, board=board, squares=squares, square_size=square_size,
                    marker_size=marker_size, dictionary=dictionary, page=page,
                    margin_mm=margin_mm, overlap_mm=overlap_mm, png=png, dpi=dpi, progress=bar)
    if as_json:
        typer.echo(json.dumps(made.to_dict(), indent=2))
        return
    lay = made.layout
    pages = (f"{lay.pages} pages: the assembly page, then the sheets row by row"
             if lay.tiled else "1 page")
    from vlcli.commands.console import display_name as shown

    typer.echo(f"wrote {shown(made.pdf_path)}: {made.artwork.title} on {lay.describe()}; {pages}")
    use = "vl calibrate --board" if made.board is not None else "vl locate / vl land --pad"
    if made.yaml_written:
        typer.echo(f"wrote {shown(made.yaml_path)}: exactly what was printed, for {use} "
                   f"{shown(made.yaml_path)}")
    else:
        typer.echo(f"kept {shown(made.yaml_path)}: the pad file printed, unchanged")
    if made.png_path is not None:
        w, h = made.png_size_px
        typer.echo(f"wrote {shown(made.png_path)}: {w} x {h} px at {made.dpi} dpi")
    typer.echo(made.artwork.info_line)
    typer.echo("Print at 100 % (actual size, not 'fit to page') and measure the 100 mm scale bar.")


class _ProgressBar:
    """A rich progress bar on stderr, started only for large rasters."""

    def __init__(self, enabled: bool) -> None:
        self.enabled, self.progress, self.task = enabled, None, None

    def __enter__(self) -> _ProgressBar:
        return self

    def __call__(self, done: int, total: int, width: int) -> None:
        if self.progress is None:
            if not self.enabled or total * width < LARGE_RASTER_PX:
                return
            from rich.progress import Progress

            from vlcli.commands.console import console

            self.progress = Progress(console=console(stderr=True), transient=True)
            self.progress.start()
            self.task = self.progress.add_task("PNG", total=total)
        self.progress.update(self.task, completed=done)

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.stop()


def register(app: typer.Typer) -> None:
    app.command("make-pad")(make_pad)
