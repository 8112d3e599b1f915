"""Reading, checking and writing pad YAML files (the format is documented in docs/pads.md).

Loading checks the whole file and reports every problem at once, each naming the file, the
field and the value.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from vlcli.pad import dictionaries
from vlcli.errors import InputError, InputErrors
from vlcli.pad import Marker, NestedSquares, Pad, Ring, Square

FORMAT_VERSION = 1
MIN_CELL_MM = 1.0  # a marker cell smaller than this does not print or detect reliably
DEFAULT_MARGIN_MM = 10.0
MAX_PAD_MM = 100_000.0  # no length or coordinate in a pad file beyond 100 m (docs/pads.md)
# A nested marker and its quiet zone may reach this far (in cells) past the outer marker's
# central cells: OpenCV ignores 13% of each cell at its edge when reading bits.
NEST_SLACK_CELLS = 0.12

_TOP_KEYS = {"vl_pad", "name", "description", "dictionary", "extent_mm", "markers", "rings",
             "nested_squares", "tolerance_mm", "survey"}
_MARKER_KEYS = {"id", "size_mm", "center_mm", "rotation_deg", "dictionary", "quiet_zone_mm",
                "nested_in", "tolerance_mm"}
MAX_TOLERANCE_MM = 50.0  # a pad built more loosely than this cannot be checked against a pose
_RING_KEYS = {"center_mm", "radius_mm", "width_mm"}
_SQUARES_KEYS = {"center_mm", "sizes_mm", "rotation_deg", "cue"}
_CUE_KEYS = {"center_mm", "size_mm"}


class _Checker:
    """Collects problems while reading one file."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def fail(self, field: str, message: str) -> None:
        self.problems.append(f"{field}: {message}")

    def keys(self, data: dict, allowed: set[str], field: str) -> None:
        for key in data:
            if key not in allowed:
                self.fail(f"{field}.{key}" if field else str(key),
                          f"unknown field (expected one of: {', '.join(sorted(allowed))})")

    def number(self, data: dict, key: str, field: str, *, default: Any = None,
               positive: bool = False, minimum: float | None = None) -> float | None:
        where = f"{field}.{key}" if field else key
        if key not in data:
            if default is None:
                self.fail(where, "missing")
            return default
        value = data[key]
        problem = _bad_number(value)
        if problem:
            self.fail(where, problem)
            return default
        if positive and value <= 0:
            self.fail(where, f"{value!r} must be greater than 0")
            return default
        if minimum is not None and value < minimum:
            self.fail(where, f"{value!r} must be at least {minimum:g}")
            return default
        return float(value)

    def point(self, data: dict, key: str, field: str, default=None) -> tuple[float, float] | None:
        where = f"{field}.{key}" if field else key
        if key not in data:
            if default is None:
                self.fail(where, "missing")
            return default
        value = data[key]
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            self.fail(where, f"{value!r} is not a pair of numbers [x, y]")
            return default
        for axis, v in zip("xy", value):
            problem = _bad_number(v)
            if problem:
                self.fail(where, f"{list(value)!r}: {axis} {problem}")
                return default
        return float(value[0]), float(value[1])

    def items(self, data: dict, key: str) -> list:
        value = data.get(key, [])
        if value is None:
            return []
        if not isinstance(value, list):
            self.fail(key, f"must be a list, got {type(value).__name__}")
            return []
        return value


def _bad_number(value: Any) -> str | None:
    """Why ``value`` cannot be a number in a pad file (None when it can)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{value!r} is not a number"
    if not math.isfinite(value):
        return f"{value!r} is not a finite number"
    if abs(value) > MAX_PAD_MM:
        return f"{value!r} is beyond {MAX_PAD_MM:g} (a pad file's largest number: 100 m)"
    return None


def _dictionary(check: _Checker, value: Any, field: str, base_dir: Path | None) -> str | None:
    """An OpenCV dictionary name, or a dictionary file relative to the pad file."""
    try:
        return dictionaries.canonical_name(value, base_dir)
    except InputError as exc:
        check.fail(field, str(exc))
        return None


def _read_marker(check: _Checker, raw: Any, field: str, default_dict: str | None,
                 base_dir: Path | None = None) -> Marker | None:
    if not isinstance(raw, dict):
        check.fail(field, f"must be a mapping, got {raw!r}")
        return None
    check.keys(raw, _MARKER_KEYS, field)
    dictionary = (_dictionary(check, raw["dictionary"], f"{field}.dictionary", base_dir)
                  if "dictionary" in raw else default_dict)
    if dictionary is None and "dictionary" not in raw:
        check.fail(f"{field}.dictionary", "missing (and no pad-wide dictionary is set)")
    marker_id = raw.get("id")
    if isinstance(marker_id, bool) or not isinstance(marker_id, int):
        check.fail(f"{field}.id", f"{marker_id!r} is not a whole number" if "id" in raw else "missing")
        marker_id = None
    elif dictionary is not None and not 0 <= marker_id < dictionaries.size(dictionary):
        shown = dictionary if dictionary in dictionaries.DICTIONARIES \
            else dictionaries.label(dictionary)
        check.fail(f"{field}.id", f"{marker_id} is outside {shown} "
                                  f"(ids 0-{dictionaries.size(dictionary) - 1})")
        marker_id = None
    size = check.number(raw, "size_mm", field, positive=True)
    center = check.point(raw, "center_mm", field)
    rotation = check.number(raw, "rotation_deg", field, default=0.0)
    nested_in = raw.get("nested_in")
    if nested_in is not None and (isinstance(nested_in, bool) or not isinstance(nested_in, int)):
        check.fail(f"{field}.nested_in", f"{nested_in!r} is not a marker id")
        nested_in = None
    if None in (dictionary, marker_id, size, center):
        return None
    cells = dictionaries.bits_per_side(dictionary) + 2
    if size / cells < MIN_CELL_MM:
        check.fail(f"{field}.size_mm", f"{size:g} mm is too small to print: its cells would be "
                                       f"{size / cells:.2f} mm (at least {MIN_CELL_MM:g} mm, "
                                       f"so at least {MIN_CELL_MM * cells:g} mm for {dictionary})")
        return None
    quiet = check.number(raw, "quiet_zone_mm", field, default=size / cells, minimum=0.0)
    tolerance = _tolerance(check, raw, field)
    return Marker(id=marker_id, size_m=size / 1000, center_m=(center[0] / 1000, center[1] / 1000),
                  dictionary=dictionary, rotation_rad=math.radians(rotation),
                  quiet_zone_m=quiet / 1000, nested_in=nested_in,
                  tolerance_m=None if tolerance is None else tolerance / 1000)


def _tolerance(check: _Checker, data: dict, field: str) -> float | None:
    """``tolerance_mm`` (the pad as built, docs/pads.md), or None when not given."""
    if "tolerance_mm" not in data:
        return None
    value = check.number(data, "tolerance_mm", field, default=math.nan, minimum=0.0)
    if value is not None and value > MAX_TOLERANCE_MM:
        check.fail(f"{field}.tolerance_mm" if field else "tolerance_mm",
                   f"{value:g} is more than {MAX_TOLERANCE_MM:g} mm: a pad built that loosely "
                   "cannot be checked against a pose")
        return None
    return None if value is None or math.isnan(value) else value


def _read_ring(check: _Checker, raw: Any, field: str) -> Ring | None:
    if not isinstance(raw, dict):
        check.fail(field, f"must be a mapping, got {raw!r}")
        return None
    check.keys(raw, _RING_KEYS, field)
    center = check.point(raw, "center_mm", field, default=(0.0, 0.0))
    radius = check.number(raw, "radius_mm", field, positive=True)
    width = check.number(raw, "width_mm", field, positive=True)
    if None in (radius, width):
        return None
    if width > radius:
        check.fail(f"{field}.width_mm", f"{width:g} is larger than radius_mm {radius:g}")
        return None
    return Ring((center[0] / 1000, center[1] / 1000), radius / 1000, width / 1000)


def _read_squares(check: _Checker, raw: Any, field: str) -> NestedSquares | None:
    if not isinstance(raw, dict):
        check.fail(field, f"must be a mapping, got {raw!r}")
        return None
    check.keys(raw, _SQUARES_KEYS, field)
    center = check.point(raw, "center_mm", field, default=(0.0, 0.0))
    rotation = check.number(raw, "rotation_deg", field, default=0.0)
    sizes = raw.get("sizes_mm")
    for i, size in enumerate(sizes if isinstance(sizes, list) else []):
        if _bad_number(size):
            check.fail(f"{field}.sizes_mm[{i}]", _bad_number(size))
            return None
    if (not isinstance(sizes, list) or len(sizes) < 2
            or not all(s > 0 for s in sizes)):
        check.fail(f"{field}.sizes_mm", f"{sizes!r} must be a list of at least two edge lengths > 0")
        return None
    if any(b >= a for a, b in zip(sizes, sizes[1:])):
        check.fail(f"{field}.sizes_mm", f"{sizes!r} must run from the outermost square inward, "
                                        "each smaller than the one before")
        return None
    cue = None
    if raw.get("cue") is not None:
        craw = raw["cue"]
        if not isinstance(craw, dict):
            check.fail(f"{field}.cue", f"must be a mapping, got {craw!r}")
            return None
        check.keys(craw, _CUE_KEYS, f"{field}.cue")
        ccenter = check.point(craw, "center_mm", f"{field}.cue")
        csize = check.number(craw, "size_mm", f"{field}.cue", positive=True)
        if ccenter is None or csize is None:
            return None
        # The cue sits inside one band and takes the opposite colour of that band.
        rot = math.radians(rotation)
        dx, dy = ccenter[0] - center[0], ccenter[1] - center[1]
        lx = math.cos(rot) * dx + math.sin(rot) * dy
        ly = -math.sin(rot) * dx + math.cos(rot) * dy
        near, far = max(abs(lx), abs(ly)) - csize / 2, max(abs(lx), abs(ly)) + csize / 2
        band = None
        for i, outer in enumerate(sizes):
            inner = sizes[i + 1] if i + 1 < len(sizes) else 0.0
            if inner / 2 <= near and far <= outer / 2 and abs(lx) + csize / 2 <= outer / 2 \
                    and abs(ly) + csize / 2 <= outer / 2:
                band = i
        if band is None:
            check.fail(f"{field}.cue", f"the cue at {list(ccenter)} (size {csize:g}) must lie "
                                       "wholly inside one band of the pattern")
            return None
        cue = Square((ccenter[0] / 1000, ccenter[1] / 1000), csize / 1000,
                     "white" if band % 2 == 0 else "black", rot)
    return NestedSquares((center[0] / 1000, center[1] / 1000), tuple(s / 1000 for s in sizes),
                         math.radians(rotation), cue)


# ---- geometry checks -------------------------------------------------------------------


def _polygons_overlap(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    """Separating-axis test for two convex polygons; touching edges do not count."""
    for poly in (a, b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() + tol * np.linalg.norm(axis) or \
                    pb.max() <= pa.min() + tol * np.linalg.norm(axis):
                return False
    return True


def _square_meets_annulus(square: np.ndarray, ring: Ring) -> bool:
    c = np.asarray(ring.center_m)
    far = np.linalg.norm(square - c, axis=1).max()
    # nearest point of the (convex) square to the ring centre
    sides = [_cross2(square[(i + 1) % 4] - square[i], c - square[i]) for i in range(4)]
    inside = all(s <= 0 for s in sides) or all(s >= 0 for s in sides)
    if inside:
        near = 0.0
    else:
        near = min(_point_segment_distance(c, square[i], square[(i + 1) % 4]) for i in range(4))
    return far > ring.inner_radius_m + 1e-9 and near < ring.radius_m - 1e-9


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    """z of the cross product of two 2-D vectors (np.cross of 2-D vectors is deprecated)."""
    return float(a[0] * b[1] - a[1] * b[0])


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-18), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def _inside(points: np.ndarray, marker: Marker, half_m: float) -> bool:
    """Are ``points`` inside the centred square of half-width ``half_m`` of ``marker``?"""
    c, s = math.cos(marker.rotation_rad), math.sin(marker.rotation_rad)
    local = (points - np.asarray(marker.center_m)) @ np.array([[c, -s], [s, c]])
    return bool(np.all(np.abs(local) <= half_m + 1e-9))


def centre_black_ids(dictionary: str) -> list[int]:
    """Ids whose central cells are all black: the only ones another marker may nest in."""
    out = []
    for marker_id in range(dictionaries.size(dictionary)):
        cells = dictionaries.marker_cells(dictionary, marker_id)
        n = cells.shape[0]
        lo, hi = (n // 2 - 1, n // 2 + 1) if n % 2 == 0 else (n // 2, n // 2 + 1)
        if (cells[lo:hi, lo:hi] == 0).all():
            out.append(marker_id)
    return out


def _check_layout(check: _Checker, markers: list[tuple[str, Marker]], rings: list[tuple[str, Ring]],
                  squares: list[tuple[str, NestedSquares]]) -> None:
    by_key = {}
    for field, m in markers:
        key = (m.dictionary, m.id)
        if key in by_key:
            check.fail(f"{field}.id", f"{m.id} is used twice (also {by_key[key][0]})")
        else:
            by_key[key] = (field, m)
    for field, m in markers:
        if m.nested_in is None:
            continue
        outer_entry = by_key.get((m.dictionary, m.nested_in))
        if outer_entry is None:
            check.fail(f"{field}.nested_in", f"{m.nested_in} is not a marker of this pad "
                                             f"in {m.dictionary}")
            continue
        ofield, outer = outer_entry
        n = outer.cells
        centre_cells = 2 if n % 2 == 0 else 1
        half = (centre_cells / 2 + NEST_SLACK_CELLS) * outer.cell_m
        if not _inside(m.outline_pad_m(m.quiet_zone_m), outer, half):
            check.fail(field, f"marker {m.id} with its quiet zone must fit in the central "
                              f"{centre_cells}x{centre_cells} cells of marker {outer.id} "
                              f"(at most {2 * half * 1000:.1f} mm across, centred on it)")
        elif outer.id not in centre_black_ids(outer.dictionary):
            ok = ", ".join(str(i) for i in centre_black_ids(outer.dictionary)) or "none"
            check.fail(f"{ofield}.id", f"marker {outer.id} cannot hold a nested marker: its "
                                       f"central cells are not all black (ids of "
                                       f"{outer.dictionary} that can: {ok})")
    # overlaps: marker vs marker (except nesting), marker vs ring, marker vs squares
    flat = [(f, m, m.outline_pad_m(m.quiet_zone_m)) for f, m in markers]
    for i, (fa, a, pa) in enumerate(flat):
        for fb, b, pb in flat[i + 1:]:
            if a.nested_in == b.id or b.nested_in == a.id:
                continue
            if _is_nested_chain(a, b, by_key) or not _polygons_overlap(pa, pb):
                continue
            check.fail(fb, f"marker {b.id} overlaps marker {a.id} ({fa}), quiet zones included")
        for fr, ring in rings:
            if _square_meets_annulus(pa, ring):
                check.fail(fa, f"marker {a.id} overlaps the ring ({fr}), quiet zone included")
        for fs, pattern in squares:
            outline = pattern.squares()[0].outline_pad_m()
            if _polygons_overlap(pa, outline):
                check.fail(fa, f"marker {a.id} overlaps the nested squares ({fs})")


def _is_nested_chain(a: Marker, b: Marker, by_key: dict) -> bool:
    """Is one of ``a``, ``b`` nested (at any depth) inside the other?"""
    for inner, outer in ((a, b), (b, a)):
        seen, m = set(), inner
        while m.nested_in is not None and m.id not in seen:
            seen.add(m.id)
            if m.nested_in == outer.id:
                return True
            entry = by_key.get((m.dictionary, m.nested_in))
            if entry is None:
                break
            m = entry[1]
    return False


def _content_bounds(pad_markers, rings, squares) -> tuple[float, float, float, float] | None:
    points = [m.outline_pad_m(m.quiet_zone_m) for m in pad_markers]
    points += [np.array([[r.center_m[0] - r.radius_m, r.center_m[1] - r.radius_m],
                         [r.center_m[0] + r.radius_m, r.center_m[1] + r.radius_m]]) for r in rings]
    points += [p.squares()[0].outline_pad_m() for p in squares]
    if not points:
        return None
    allp = np.vstack(points)
    return (float(allp[:, 0].min()), float(allp[:, 1].min()),
            float(allp[:, 0].max()), float(allp[:, 1].max()))


def pad_from_dict(data: Any, source: str | None = None) -> Pad:
    """Build and validate a :class:`Pad` from parsed YAML; raises :class:`InputErrors`."""
    check = _Checker()
    if not isinstance(data, dict):
        raise InputError("a pad file must be a YAML mapping", source=source)
    check.keys(data, _TOP_KEYS, "")
    version = data.get("vl_pad", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        check.fail("vl_pad", f"format version {version!r} is not supported (this vl reads {FORMAT_VERSION})")
    name = data.get("name") or (Path(source).stem if source else "pad")
    if not isinstance(name, str) or not name:
        check.fail("name", f"{name!r} must be a non-empty string")
        name = "pad"
    tolerance = _tolerance(check, data, "")
    if "survey" in data and not isinstance(data["survey"], dict):
        # vl survey-pad's record of how the markers were measured; it reads nothing from it
        check.fail("survey", f"must be a mapping (as vl survey-pad writes it, "
                             f"docs/survey-pad.md), got {data['survey']!r}")
    base_dir = Path(source).parent if source else None
    default_dict = (_dictionary(check, data["dictionary"], "dictionary", base_dir)
                    if "dictionary" in data else None)
    markers = []
    for i, raw in enumerate(check.items(data, "markers")):
        m = _read_marker(check, raw, f"markers[{i}]", default_dict, base_dir)
        if m is not None:
            markers.append((f"markers[{i}]", m))
    rings = []
    for i, raw in enumerate(check.items(data, "rings")):
        r = _read_ring(check, raw, f"rings[{i}]")
        if r is not None:
            rings.append((f"rings[{i}]", r))
    squares = []
    for i, raw in enumerate(check.items(data, "nested_squares")):
        s = _read_squares(check, raw, f"nested_squares[{i}]")
        if s is not None:
            squares.append((f"nested_squares[{i}]", s))
    if not check.problems and not markers and not squares:
        check.fail("markers", "the pad has nothing to detect: give markers or nested_squares")
    if not check.problems:
        _check_layout(check, markers, rings, squares)
    content = _content_bounds([m for _, m in markers], [r for _, r in rings],
                              [s for _, s in squares])
    bounds = None
    if "extent_mm" in data:
        extent = check.point(data, "extent_mm", "")
        if extent is not None:
            if extent[0] <= 0 or extent[1] <= 0:
                check.fail("extent_mm", f"{list(extent)} must be positive")
            else:
                w, h = extent[0] / 2000, extent[1] / 2000
                bounds = (-w, -h, w, h)
                if content and (content[0] < -w - 1e-9 or content[1] < -h - 1e-9
                                or content[2] > w + 1e-9 or content[3] > h + 1e-9):
                    check.fail("extent_mm", f"{list(extent)} mm does not hold everything on the pad "
                                            f"(needs {(content[2] - content[0]) * 1000:.0f} x "
                                            f"{(content[3] - content[1]) * 1000:.0f} mm)")
    if check.problems:
        raise InputErrors(check.problems, source=source)
    if bounds is None:
        margin = DEFAULT_MARGIN_MM / 1000
        bounds = (content[0] - margin, content[1] - margin, content[2] + margin, content[3] + margin)
    description = data.get("description", "")
    return Pad(name=name, markers=tuple(m for _, m in markers), rings=tuple(r for _, r in rings),
               nested_squares=tuple(s for _, s in squares), bounds_m=bounds,
               description=str(description or ""), source=source,
               tolerance_m=None if tolerance is None else tolerance / 1000)


def load_pad_file(path: str | Path) -> Pad:
    """Read and validate a pad YAML file."""
    from vlcli.yaml_file import load_yaml_file

    return pad_from_dict(load_yaml_file(path), source=str(path))


def pad_to_dict(pad: Pad) -> dict:
    """The pad as the YAML mapping :func:`pad_from_dict` reads back to an equal pad."""

    def mm(v: float) -> float:
        return round(v * 1000, 6)

    def deg(r: float) -> float:
        return round(math.degrees(r), 9)

    out: dict[str, Any] = {"vl_pad": FORMAT_VERSION, "name": pad.name}
    if pad.description:
        out["description"] = pad.description
    xmin, ymin, xmax, ymax = pad.bounds_m
    if abs(xmin + xmax) < 1e-9 and abs(ymin + ymax) < 1e-9:
        out["extent_mm"] = [mm(xmax - xmin), mm(ymax - ymin)]
    if pad.tolerance_m is not None:
        out["tolerance_mm"] = mm(pad.tolerance_m)
    if pad.markers:
        out["markers"] = []
        for m in pad.markers:
            entry = {"id": m.id, "dictionary": m.dictionary, "size_mm": mm(m.size_m),
                     "center_mm": [mm(m.center_m[0]), mm(m.center_m[1])],
                     "rotation_deg": deg(m.rotation_rad), "quiet_zone_mm": mm(m.quiet_zone_m)}
            if m.nested_in is not None:
                entry["nested_in"] = m.nested_in
            if m.tolerance_m is not None:
                entry["tolerance_mm"] = mm(m.tolerance_m)
            out["markers"].append(entry)
    if pad.rings:
        out["rings"] = [{"center_mm": [mm(r.center_m[0]), mm(r.center_m[1])],
                         "radius_mm": mm(r.radius_m), "width_mm": mm(r.width_m)} for r in pad.rings]
    if pad.nested_squares:
        out["nested_squares"] = []
        for p in pad.nested_squares:
            entry = {"center_mm": [mm(p.center_m[0]), mm(p.center_m[1])],
                     "sizes_mm": [mm(s) for s in p.sizes_m], "rotation_deg": deg(p.rotation_rad)}
            if p.cue is not None:
                entry["cue"] = {"center_mm": [mm(p.cue.center_m[0]), mm(p.cue.center_m[1])],
                                "size_mm": mm(p.cue.size_m)}
            out["nested_squares"].append(entry)
    return out


def dump_pad(pad: Pad) -> str:
    import yaml

    header = (f"# vl pad file (docs/pads.md). Lengths in millimetres, angles in degrees.\n"
              f"# {pad.summary()}\n")
    return header + yaml.safe_dump(pad_to_dict(pad), sort_keys=False)
