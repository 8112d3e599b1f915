"""``vl locate --points CSV``: seed 000's reference points, read and checked.

The CSV has a header with ``x_m,y_m,u_px,v_px`` (any order, each once; an optional ``name``
column labels rows; unnamed columns, as trailing commas leave, are ignored). A row with all
four numbers is a reference: a point on the ground plane (metres) and where the image shows it
(pixels). A row with ``x_m`` and ``y_m`` empty is an image point to position on the ground. An
optional ``frame`` (or ``t_s``) column makes the file a sequence: the rows of each value are
one image. Every problem is reported with its line and column.

:func:`locate_points` fits each frame and positions its points and the camera
(:mod:`vlcli.estimation.reverse`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlcli.camera import CameraModel
from vlcli.errors import InputError, InputErrors
from vlcli.estimation.reverse import CameraPosition

COLUMNS = ("x_m", "y_m", "u_px", "v_px")
OPTIONAL = ("name", "frame", "t_s")
MIN_REFERENCES = 4
# Every check and fit grows linearly with the rows; these bound what one file may ask for
# (a million rows take about a minute and a gigabyte).
MAX_ROWS = 1_000_000
MAX_BYTES = 200_000_000


@dataclass(frozen=True)
class PointsTable:
    """References (ground point and image point) and image points to position."""

    source: str
    reference_names: tuple[str, ...]
    world_xy_m: np.ndarray  # (N, 2)
    image_uv_px: np.ndarray  # (N, 2)
    query_names: tuple[str, ...]
    query_uv_px: np.ndarray  # (M, 2)
    frame: str | None = None  # the ``frame`` value of a sequence's rows
    t_s: float | None = None  # their ``t_s``

    @property
    def label(self) -> str:
        """How messages name this frame's rows (empty for a single image)."""
        if self.frame is not None:
            return f"frame {self.frame}"
        return f"t_s {self.t_s:g}" if self.t_s is not None else ""


def read_points(path: str | Path) -> list[PointsTable]:
    """The table in ``path``, one :class:`PointsTable` per frame (one for a single image);
    :class:`InputError` naming the line and column of every problem."""
    path = Path(path)
    source = str(path)
    try:
        if path.is_file() and path.stat().st_size > MAX_BYTES:
            raise InputError(f"{path.stat().st_size} bytes: a points CSV holds at most "
                             f"{MAX_BYTES // 1_000_000} MB", source=source)
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError("no such file", source=source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", source=source) from None
    lines = text.splitlines()
    if len(lines) > MAX_ROWS + 1:
        raise InputError(f"{len(lines) - 1} rows: a points CSV holds at most {MAX_ROWS} rows "
                         "below its header", source=source)
    rows = list(csv.reader(lines))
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
    frames: dict[tuple, dict] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        cells = {c: (row[i].strip() if i < len(row) else "") for c, i in col.items()}
        name = cells.get("name") or f"line {line}"
        key = _frame_key(cells, line, problems)
        if key is None:
            continue
        frame = frames.setdefault(key, {"refs": [], "ref_names": [], "queries": [],
                                        "query_names": [], "lines": []})
        frame["lines"].append(line)
        refs, ref_names = frame["refs"], frame["ref_names"]
        queries, query_names = frame["queries"], frame["query_names"]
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
    if not frames:
        raise InputError(f"no rows below the header; needs at least {MIN_REFERENCES} references",
                         source=source)
    tables = []
    for (frame, t_s), f in frames.items():
        refs = np.array(f["refs"], dtype=float).reshape(-1, 4)
        table = PointsTable(source, tuple(f["ref_names"]), np.ascontiguousarray(refs[:, :2]),
                            np.ascontiguousarray(refs[:, 2:]),
                            tuple(f["query_names"]),
                            np.array(f["queries"], dtype=float).reshape(-1, 2), frame, t_s)
        if len(f["refs"]) < MIN_REFERENCES:
            where = f"{table.label} (" + _lines(f["lines"]) + ")" if table.label else \
                _lines(f["lines"])
            raise InputError(f"{where}: {len(f['refs'])} reference point(s) (rows with x_m, y_m, "
                             f"u_px, v_px); a homography needs at least {MIN_REFERENCES}",
                             source=source)
        tables.append(table)
    return tables


def _lines(lines: list[int]) -> str:
    return ("line " if len(lines) == 1 else "lines ") + ", ".join(map(str, lines))


def _frame_key(cells: dict, line: int, problems: list[str]) -> tuple | None:
    """(frame, t_s) of a row of a sequence, (None, None) without those columns; None (and a
    problem) when a row of a sequence lacks it."""
    key = []
    for c in ("frame", "t_s"):
        if c not in cells:
            key.append(None)
            continue
        if cells[c] == "":
            problems.append(f"line {line}, {c}: empty; every row of a sequence needs its {c}")
            return None
        if c == "frame":
            key.append(cells[c])
            continue
        try:
            v = float(cells[c])
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            problems.append(f"line {line}, t_s: {cells[c]!r} is not a finite number")
            return None
        key.append(v)
    return tuple(key)


@dataclass(frozen=True)
class CameraRequest:
    """How to find the camera (docs/locate.md, "--points"): a given height (constant
    altitude), a camera file (calibrated), or neither (variable altitude, with the focal length
    given or from the view); the uncalibrated modes need the image size."""

    height_m: float | None = None
    camera: CameraModel | None = None
    focal_px: float | None = None
    image_size_px: tuple[int, int] | None = None


@dataclass(frozen=True)
class PointsResult:
    """The fitted homography, each reference's residual, each further point's position and the
    camera's position (or why it is not given)."""

    table: PointsTable
    H: np.ndarray  # image pixels (undistorted with a camera file) -> ground metres
    rms_px: float
    residuals_px: np.ndarray  # (N, 2)
    residuals_m: np.ndarray  # (N, 2)
    query_xy_m: np.ndarray  # (M, 2)
    camera_position: CameraPosition | None = None
    camera_reason: str | None = None  # why there is no camera position

    def to_json(self) -> dict:
        t = self.table
        out = {"source": t.source}
        if t.frame is not None:
            out["frame"] = t.frame
        if t.t_s is not None:
            out["t_s"] = t.t_s
        out.update({
            "homography": np.round(self.H, 12).tolist(),
            "homography_maps": "image pixels (u, v, 1) to ground metres (x, y, 1)",
            "rms_px": round(self.rms_px, 6),
            "residuals": [  # whole arrays rounded at once: a table may hold many rows
                {"name": n, "x_m": w[0], "y_m": w[1], "u_px": p[0], "v_px": p[1],
                 "residual_px": r_px, "residual_m": r_m, "residual_uv_px": rp,
                 "residual_xy_m": rm}
                for n, w, p, r_px, r_m, rp, rm in zip(
                    t.reference_names, t.world_xy_m.tolist(), t.image_uv_px.tolist(),
                    np.round(np.hypot(*self.residuals_px.T), 6).tolist(),
                    np.round(np.hypot(*self.residuals_m.T), 6).tolist(),
                    np.round(self.residuals_px, 6).tolist(),
                    np.round(self.residuals_m, 6).tolist())],
            "points": [
                {"name": n, "u_px": p[0], "v_px": p[1], "x_m": xy[0], "y_m": xy[1]}
                for n, p, xy in zip(t.query_names, t.query_uv_px.tolist(),
                                    np.round(self.query_xy_m, 6).tolist())],
        })
        if self.camera_position is not None:
            out.update(self.camera_position.to_json())
        else:
            out.update({"camera_position_m": None, "camera_position_sigma_m": None,
                        "camera_position_method": None,
                        "camera_position_reason": self.camera_reason})
        return out


NO_SIZE = ("no camera position: the uncalibrated modes put the principal point at the image "
           "centre and need the image size (--image-size-px WxH), or give a camera file "
           "(--camera)")


def locate_points(table: PointsTable, request: CameraRequest = CameraRequest()) -> PointsResult:
    """Seed 000: the ground homography of the references, every further point on the ground,
    and the camera's position (:mod:`vlcli.estimation.reverse`) as ``request`` asks."""
    from vlcli.estimation import reverse
    from vlcli.estimation.focal import FocalUnobservable
    from vlcli.estimation.planar import fit_ground_homography, ideal_pixels, image_to_ground

    source = f"{table.source}: {table.label}" if table.label else table.source
    camera = request.camera
    image = table.image_uv_px if camera is None else ideal_pixels(camera, table.image_uv_px)
    fit = fit_ground_homography(table.world_xy_m, image, names=table.reference_names,
                                source=source)
    queries = table.query_uv_px if camera is None or not len(table.query_uv_px) \
        else ideal_pixels(camera, table.query_uv_px)
    xy = image_to_ground(fit.H, queries) if len(queries) else np.zeros((0, 2))
    depth = np.column_stack([queries, np.ones(len(queries))]) @ fit.H[2] if len(queries) \
        else np.zeros(0)
    # the references' side of the horizon: the sign their own image points give
    side = np.sign(np.median(np.column_stack([image, np.ones(len(image))]) @ fit.H[2]))
    beyond = [n for n, d, p in zip(table.query_names, depth, xy)
              if not (d * side > 0 and np.all(np.isfinite(p)))]
    if beyond:
        raise InputError(f"point(s) {', '.join(beyond)} lie beyond the horizon of the references' "
                         "homography: above it the image shows no ground", source=source)
    position, reason = None, None
    size = camera.size if camera is not None else request.image_size_px
    try:
        if camera is not None:
            position = reverse.calibrated(table.world_xy_m, table.image_uv_px, camera)
        elif size is None:
            reason = NO_SIZE
        elif request.height_m is not None:
            position = reverse.constant_altitude(fit, table.world_xy_m, size, request.height_m,
                                                 source=source)
        else:
            position = reverse.variable_altitude(fit, table.world_xy_m, size, request.focal_px)
    except FocalUnobservable as exc:
        reason = f"no camera position: {exc}"
    return PointsResult(table, fit.H, fit.rms_px, fit.residuals_px, fit.residuals_m, xy,
                        position, reason)
