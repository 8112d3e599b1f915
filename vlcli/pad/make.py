"""``vl make-pad``'s core: a pad or calibration board to a PDF, its YAML file beside it and
optionally a PNG raster; everything is written or nothing is.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from vlcli.pad import pdf as pad_pdf
from vlcli.atomic import Staging, same_file
from vlcli.errors import InputError

DEFAULT_DPI = 300
MIN_DPI, MAX_DPI = 10, 2400
MAX_PNG_PIXELS = 1_000_000_000
_BOARD_OPTIONS = ("--squares", "--square-size", "--marker-size", "--dict")

Progress = Callable[[int, int, int], None]  # (rows done, rows in all, pixels per row)


@dataclass(frozen=True)
class MadePad:
    """What was written."""

    artwork: pad_pdf.Artwork
    layout: pad_pdf.Layout
    pdf_path: Path
    yaml_path: Path
    yaml_written: bool  # False when the YAML beside the PDF is the input pad file itself
    pad: object | None = None  # vlcli.pad.Pad
    board: object | None = None  # vlcli.pad.board.Board
    png_path: Path | None = None
    png_size_px: tuple[int, int] | None = None
    dpi: int | None = None

    def to_dict(self) -> dict:
        lay = self.layout
        out = {
            "pdf": str(self.pdf_path), "yaml": str(self.yaml_path),
            "yaml_written": self.yaml_written,
            "png": str(self.png_path) if self.png_path else None,
            "png_px": list(self.png_size_px) if self.png_size_px else None, "dpi": self.dpi,
            "page": lay.paper, "page_mm": [round(v, 3) for v in lay.page_mm],
            "columns": lay.columns, "rows": lay.rows, "sheets": len(lay.sheets), "pages": lay.pages,
            "overlap_mm": lay.overlap_mm, "margin_mm": lay.margin_mm,
            "info_line": self.artwork.info_line, "pad": None, "board": None,
        }
        if self.pad is not None:
            w, h = self.pad.size_m
            out["pad"] = {
                "name": self.pad.name, "size_mm": [round(w * 1000, 3), round(h * 1000, 3)],
                "markers": [{"id": m.id, "dictionary": m.dictionary,
                             "size_mm": round(m.size_m * 1000, 6),
                             "center_mm": [round(c * 1000, 6) for c in m.center_m],
                             "tolerance_mm": _mm(m.tolerance_m)}
                            for m in self.pad.markers],
                "tolerance_mm": _mm(self.pad.tolerance_m),
            }
        if self.board is not None:
            b = self.board
            out["board"] = {"kind": b.kind, "squares": [b.squares_x, b.squares_y],
                            "inner_corners": list(b.inner_corners),
                            "square_size_mm": round(b.square_m * 1000, 6),
                            "marker_size_mm": round(b.marker_m * 1000, 6) if b.marker_m else None,
                            "dictionary": b.dictionary if b.kind == "charuco" else None,
                            "description": b.describe()}
        return out


def _mm(value_m: float | None) -> float | None:
    return None if value_m is None else round(value_m * 1000, 6)


def make_pad(output: str | Path | None = None, *, pad: str | None = None, board: str | None = None,
             squares: str | None = None, square_size: str | None = None,
             marker_size: str | None = None, dictionary: str | None = None, page: str = "a4",
             margin_mm: float | None = None, overlap_mm: float | None = None, png: bool = False,
             dpi: int | None = None, progress: Progress | None = None, registry=None) -> MadePad:
    """Print ``pad`` (a name or YAML path) or a ``board`` ("charuco"/"chessboard") to ``output``.

    Everything is checked before anything is written; files appear only once all are complete.
    ``dpi`` implies ``png``; None for ``margin_mm``, ``overlap_mm`` means the default.
    """
    the_pad, the_board = _subject(pad, board, squares, square_size, marker_size, dictionary,
                                  registry)
    if the_board is not None:
        from vlcli.pad.board import dump_board

        artwork, yaml_text = pad_pdf.board_artwork(the_board), dump_board(the_board)
        sx, sy = the_board.squares_x, the_board.squares_y
        default_name = f"{the_board.kind}-{sx}x{sy}.pdf"
    else:
        artwork, yaml_text = pad_pdf.pad_artwork(the_pad), None
        default_name = f"{the_pad.name}.pdf"
    layout = pad_pdf.plan_layout(
        artwork, pad_pdf.parse_page(page),
        pad_pdf.DEFAULT_MARGIN_MM if margin_mm is None else margin_mm,
        pad_pdf.DEFAULT_OVERLAP_MM if overlap_mm is None else overlap_mm)
    if the_pad is not None:  # the pad file says how closely this tiling can be assembled
        from vlcli.pad import tolerance
        from vlcli.pad.file import dump_pad

        the_pad = tolerance.tiled(the_pad, layout)
        yaml_text = dump_pad(the_pad)

    png = png or dpi is not None
    dpi = DEFAULT_DPI if dpi is None else dpi
    png_size = _png_size(artwork.bounds_m, dpi) if png else None

    pdf_path = Path(output) if output is not None else Path(default_name)
    if pdf_path.suffix.lower() != ".pdf":
        raise InputError("the output must be a .pdf file (the YAML and PNG are written beside it)",
                         source=str(pdf_path))
    yaml_path, png_path = pdf_path.with_suffix(".yaml"), pdf_path.with_suffix(".png")
    source = getattr(the_pad, "source", None)
    yaml_written = not (source and same_file(source, yaml_path))
    targets = [pdf_path] + ([yaml_path] if yaml_written else []) + ([png_path] if png else [])
    _check_targets(targets)

    pdf_bytes = pad_pdf.render_pdf(artwork, layout, yaml_path.name)
    with Staging() as stage:
        stage.write(pdf_path, lambda p: p.write_bytes(pdf_bytes))
        if yaml_written:
            stage.write(yaml_path, lambda p: p.write_bytes(yaml_text.encode("utf-8")))
        if png:
            def fill_png(p: Path) -> None:
                with open(p, "wb") as f:
                    write_png(f, artwork.shapes, artwork.bounds_m, dpi, progress)

            stage.write(png_path, fill_png)
        stage.commit()
    return MadePad(artwork, layout, pdf_path, yaml_path, yaml_written, the_pad, the_board,
                   png_path if png else None, png_size, dpi if png else None)


def _subject(pad, board, squares, square_size, marker_size, dictionary, registry):
    """The pad or the board the user asked for (exactly one)."""
    board_options = dict(zip(_BOARD_OPTIONS, (squares, square_size, marker_size, dictionary)))
    if board is None:
        given = [name for name, value in board_options.items() if value is not None]
        if given:
            raise InputError(f"{given[0]} describes a calibration board: use it with --board",
                             field=given[0])
        if pad is None:
            from vlcli import plugins

            known = ", ".join((registry or plugins.registry()).names("pads")) or "none"
            raise InputError(f"say what to print: a pad (built-in: {known}; or a YAML file) or "
                             "--board charuco|chessboard")
        from vlcli.pad.resolve import resolve_pad

        return resolve_pad(pad, registry), None
    if pad is not None:
        raise InputError(f"give a pad ({pad!r}) or --board, not both", field="--board")
    from vlcli.pad.board import KINDS, make_board

    if str(board).lower() not in KINDS:
        raise InputError(f"unknown board {board!r} (known: {', '.join(KINDS)})", field="--board")
    if squares is None:
        raise InputError("--board needs --squares, counted as printed (e.g. 7x5)",
                         field="--squares")
    if square_size is None:
        raise InputError("--board needs --square-size (e.g. 30mm)", field="--square-size")
    return None, make_board(board, squares, square_size, marker_size, dictionary)


def _png_size(bounds_m, dpi) -> tuple[int, int]:
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not MIN_DPI <= dpi <= MAX_DPI:
        raise InputError(f"{dpi!r} must be a whole number from {MIN_DPI} to {MAX_DPI}",
                         field="--dpi")
    px_per_m = dpi / 0.0254
    xmin, ymin, xmax, ymax = bounds_m
    size = max(1, round((xmax - xmin) * px_per_m)), max(1, round((ymax - ymin) * px_per_m))
    if size[0] * size[1] > MAX_PNG_PIXELS:
        raise InputError(f"{dpi} dpi makes a {size[0]} x {size[1]} px image, more than "
                         f"{MAX_PNG_PIXELS // 1_000_000} megapixels: lower it", field="--dpi")
    return size


def _check_targets(targets: list[Path]) -> None:
    for target in targets:
        parent = target.parent
        if not parent.is_dir():
            why = "not a directory" if parent.exists() else "no such directory"
            raise InputError(f"cannot write: {why} {str(parent)!r}", source=str(target))
        if target.is_dir():
            raise InputError("cannot write: it is a directory", source=str(target))


# ---- PNG ----------------------------------------------------------------------------------


def write_png(file, shapes, bounds_m, dpi: int, progress: Progress | None = None,
              band_px: int = 2_000_000) -> tuple[int, int]:
    """The artwork as an 8-bit grey PNG at ``dpi``, its resolution stored (pHYs), rasterised
    in bands so that even a pad metres across fits in memory."""
    from vlcli.pad.drawing import rasterize

    px_per_m = dpi / 0.0254
    xmin, ymin, xmax, ymax = bounds_m
    width, height = max(1, round((xmax - xmin) * px_per_m)), max(1, round((ymax - ymin) * px_per_m))

    def chunk(kind: bytes, data: bytes) -> None:
        file.write(struct.pack(">I", len(data)) + kind + data
                   + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    file.write(b"\x89PNG\r\n\x1a\n")
    chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
    chunk(b"pHYs", struct.pack(">IIB", round(px_per_m), round(px_per_m), 1))
    compressor = zlib.compressobj(6)
    rows = max(1, band_px // width)
    for r0 in range(0, height, rows):
        r1 = min(height, r0 + rows)
        band_m = (xmin, ymax - r1 / px_per_m, xmin + width / px_per_m, ymax - r0 / px_per_m)
        band = rasterize(None, px_per_m, shapes=shapes, bounds_m=band_m)
        data = compressor.compress(np.hstack([np.zeros((r1 - r0, 1), np.uint8), band]).tobytes())
        if data:
            chunk(b"IDAT", data)
        if progress is not None:
            progress(r1, height, width)
    chunk(b"IDAT", compressor.flush())
    chunk(b"IEND", b"")
    return width, height
