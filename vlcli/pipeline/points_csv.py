"""``vl locate --points CSV``: seed 000's reference points, read and checked.

The CSV has a header with ``x_m,y_m,u_px,v_px`` (any order, each once; an optional ``name``
column labels rows; unnamed columns, as trailing commas leave, are ignored). A row with all four numbers is a reference: a point on the ground plane (metres) and
where the image shows it (pixels). A row with ``x_m`` and ``y_m`` empty is an image point to
position on the ground. Every problem is reported with its line and column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlcli.errors import InputError, InputErrors

COLUMNS = ("x_m", "y_m", "u_px", "v_px")
OPTIONAL = ("name",)
MIN_REFERENCES = 4


@dataclass(frozen=True)
class PointsTable:
    """References (ground point and image point) and image points to position."""

    source: str
    reference_names: tuple[str, ...]
    world_xy_m: np.ndarray  # (N, 2)
    image_uv_px: np.ndarray  # (N, 2)
    query_names: tuple[str, ...]
    query_uv_px: np.ndarray  # (M, 2)


def read_points(path: str | Path) -> PointsTable:
    """The table in ``path``; :class:`InputError` naming the line and column of every problem."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError("no such file", source=source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", source=source) from None
    rows = list(csv.reader(text.splitlines()))
    while rows and not any(c.strip() for c in rows[0]):
        rows.pop(0)
    if not rows:
        raise InputError(f"empty; needs a header {','.join(COLUMNS)}", source=source)
    header = [c.strip() for c in rows[0]]
    named = [c for c in header if c]  # unnamed columns (a trailing comma) are ignored
    missing = [c for c in COLUMNS if c not in header]
    unknown = [c for c in named if c not in COLUMNS + OPTIONAL]
    repeated = sorted({c for c in named if named.count(c) > 1})
    if missing or unknown or repeated:
        what = "; ".join(filter(None, [
            f"missing column(s) {', '.join(missing)}" if missing else "",
            f"unknown column(s) {', '.join(unknown)}" if unknown else "",
            f"repeated column(s) {', '.join(repeated)}" if repeated else ""]))
        raise InputError(f"header {','.join(header)!r}: {what} (needs {','.join(COLUMNS)}, "
                         "optionally name)", source=source, field="line 1")
    col = {c: header.index(c) for c in named}
    problems: list[str] = []
    refs, ref_names, queries, query_names = [], [], [], []
    for line, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        cells = {c: (row[i].strip() if i < len(row) else "") for c, i in col.items()}
        name = cells.get("name") or f"line {line}"
        values = {}
        for c in COLUMNS:
            if cells[c] == "":
                continue
            try:
                v = float(cells[c])
            except ValueError:
                problems.append(f"line {line}, {c}: {cells[c]!r} is not a number")
                continue
            if not math.isfinite(v):
                problems.append(f"line {line}, {c}: {cells[c]!r} is not a finite number")
                continue
            values[c] = v
        given = {c for c in COLUMNS if cells[c] != ""}
        if not {"u_px", "v_px"} <= given:
            lacking = ", ".join(c for c in ("u_px", "v_px") if c not in given)
            problems.append(f"line {line}: {lacking} empty; every row needs its image point")
            continue
        if given >= set(COLUMNS):
            if set(values) >= set(COLUMNS):
                refs.append([values[c] for c in COLUMNS])
                ref_names.append(name)
        elif given & {"x_m", "y_m"}:
            lacking = "x_m" if "x_m" not in given else "y_m"
            problems.append(f"line {line}: {lacking} empty; give both x_m and y_m (a reference) "
                            "or neither (a point to position)")
        elif {"u_px", "v_px"} <= set(values):
            queries.append([values["u_px"], values["v_px"]])
            query_names.append(name)
    if problems:
        raise InputErrors(problems, source=source)
    if len(refs) < MIN_REFERENCES:
        raise InputError(f"{len(refs)} reference point(s) (rows with x_m, y_m, u_px, v_px); a "
                         f"homography needs at least {MIN_REFERENCES}", source=source)
    refs_arr = np.array(refs, dtype=float)
    return PointsTable(source, tuple(ref_names), refs_arr[:, :2], refs_arr[:, 2:],
                       tuple(query_names), np.array(queries, dtype=float).reshape(-1, 2))


@dataclass(frozen=True)
class PointsResult:
    """The fitted homography, each reference's residual and each further point's position."""

    table: PointsTable
    H: np.ndarray  # image pixels -> ground metres
    rms_px: float
    residuals_px: np.ndarray  # (N, 2)
    residuals_m: np.ndarray  # (N, 2)
    query_xy_m: np.ndarray  # (M, 2), nan beyond the horizon

    def to_json(self) -> dict:
        t = self.table
        return {
            "source": t.source,
            "homography": np.round(self.H, 12).tolist(),
            "homography_maps": "image pixels (u, v, 1) to ground metres (x, y, 1)",
            "rms_px": round(self.rms_px, 6),
            "residuals": [
                {"name": n, "x_m": float(w[0]), "y_m": float(w[1]), "u_px": float(p[0]),
                 "v_px": float(p[1]), "residual_px": round(float(np.hypot(*rp)), 6),
                 "residual_m": round(float(np.hypot(*rm)), 6),
                 "residual_uv_px": np.round(rp, 6).tolist(), "residual_xy_m": np.round(rm, 6).tolist()}
                for n, w, p, rp, rm in zip(t.reference_names, t.world_xy_m, t.image_uv_px,
                                           self.residuals_px, self.residuals_m)],
            "points": [
                {"name": n, "u_px": float(p[0]), "v_px": float(p[1]),
                 "x_m": _finite(xy[0]), "y_m": _finite(xy[1])}
                for n, p, xy in zip(t.query_names, t.query_uv_px, self.query_xy_m)],
        }


def _finite(v: float) -> float | None:
    return round(float(v), 6) if math.isfinite(v) else None


def locate_points(table: PointsTable) -> PointsResult:
    """Seed 000's mode: the ground homography of the references, then every further point."""
    from vlcli.estimation.planar import fit_ground_homography, image_to_ground

    fit = fit_ground_homography(table.world_xy_m, table.image_uv_px,
                                names=table.reference_names, source=table.source)
    xy = image_to_ground(fit.H, table.query_uv_px) if len(table.query_uv_px) \
        else np.zeros((0, 2))
    return PointsResult(table, fit.H, fit.rms_px, fit.residuals_px, fit.residuals_m, xy)
