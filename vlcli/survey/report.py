"""What a survey found: each marker's displacement and its sigma, the sheets they lie on, a
verdict naming what to fix, and the surveyed pad with its ``survey`` section (docs/survey-pad.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vlcli.pad import Marker, Pad
from vlcli.pad.tolerance import PRINT_TOLERANCE_MM
from vlcli.survey.adjust import Adjustment, Body
from vlcli.survey.sheets import SheetArea, Tiling

DEFAULT_TOLERANCE_MM = 1.0  # a sheet this close to its place is left as it is
SIGNIFICANT = 3.0  # a displacement counts once it is this many sigmas
STRADDLE_SHARE = 0.98  # a marker with less than this on one sheet lies across a cut line
TAPING_LIMIT_M = 0.015  # a sheet this far off was hardly taped so: a layout other than the file's
SHOWN = 3  # further places off the verdict names (the table and the file list them all)


@dataclass(frozen=True)
class MarkerSurvey:
    marker: Marker  # as the pad file has it
    surveyed: Marker  # as built
    displacement_m: np.ndarray  # (2,) of its centre
    displacement_cov_m2: np.ndarray  # (2, 2)
    turn_rad: float
    turn_sigma_rad: float
    scale: float  # ds: its size is (1 + ds) times the file's
    scale_sigma: float
    corner_sigma_m: float  # the largest per-axis sigma of its four corners as surveyed
    photos: int  # photos that saw it whole
    sheets: tuple[tuple[SheetArea, float], ...]  # the sheets holding it, share of its area

    @property
    def offset_m(self) -> float:
        return float(np.hypot(*self.displacement_m))

    @property
    def offset_sigma_m(self) -> float:
        """Sigma of :attr:`offset_m` (along the displacement; the larger axis when it is 0)."""
        d = self.displacement_m
        n = float(np.hypot(*d))
        if n < 1e-12:
            return float(math.sqrt(max(np.linalg.eigvalsh(self.displacement_cov_m2).max(), 0.0)))
        u = d / n
        return float(math.sqrt(max(u @ self.displacement_cov_m2 @ u, 0.0)))

    @property
    def sigma_m(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.displacement_cov_m2), 0.0, None))

    @property
    def straddles(self) -> bool:
        return bool(self.sheets) and self.sheets[0][1] < STRADDLE_SHARE

    def significant(self, tolerance_m: float) -> bool:
        return self.offset_m > tolerance_m and self.offset_m > SIGNIFICANT * self.offset_sigma_m


@dataclass(frozen=True)
class Verdict:
    ok: bool  # every marker within the tolerance (or not significantly beyond it)
    text: str
    sheets: tuple[int, ...] = ()  # the sheets to fix, worst first
    markers: tuple[int, ...] = ()  # the markers beyond the tolerance, worst first


def marker_surveys(pad: Pad, bodies: list[Body], adjustment: Adjustment, seen: dict,
                   tiling: Tiling) -> list[MarkerSurvey]:
    """Every marker of ``pad`` as built; ``seen`` counts photos per (dictionary, id)."""
    body_of = {(m.dictionary, m.id): b for b, body in enumerate(bodies) for m in body.markers}
    k = adjustment.params_per_body
    out = []
    for m in pad.markers:
        b = body_of[(m.dictionary, m.id)]
        centre = np.asarray(m.center_m, dtype=float)
        moved = adjustment.moved(b, centre[None])[0]
        turn, ds = float(adjustment.turn_rad[b]), float(adjustment.scale[b])
        cov = adjustment.body_covariance(b)
        A = _point_jacobian(centre - adjustment.anchors_m[b], turn, ds, k)
        corner_var = [np.diag(J @ cov @ J.T).max() for J in (
            _point_jacobian(p - adjustment.anchors_m[b], turn, ds, k)
            for p in m.corners_pad_m()[:, :2])]
        corner_sigma = math.sqrt(max(max(corner_var), 0.0))
        surveyed = dataclasses.replace(
            m, center_m=(float(moved[0]), float(moved[1])), rotation_rad=m.rotation_rad + turn,
            size_m=m.size_m * (1 + ds),
            tolerance_m=round(math.hypot(PRINT_TOLERANCE_MM / 1000, corner_sigma), 6))
        out.append(MarkerSurvey(
            m, surveyed, moved - centre, A @ cov @ A.T, turn, math.sqrt(max(cov[2, 2], 0.0)),
            ds, math.sqrt(max(cov[3, 3], 0.0)) if k == 4 else 0.0, corner_sigma,
            int(seen.get((m.dictionary, m.id), 0)), tuple(tiling.shares(m))))
    return out


def _point_jacobian(rel: np.ndarray, turn: float, ds: float, k: int) -> np.ndarray:
    """d(a nominal point as built) / d(dx, dy, dtheta[, ds]) of its body; ``rel`` is the
    point's nominal offset from the body's anchor."""
    c, s = math.cos(turn), math.sin(turn)
    A = np.zeros((2, k))
    A[:, :2] = np.eye(2)
    A[:, 2] = (1 + ds) * np.array([-s * rel[0] - c * rel[1], c * rel[0] - s * rel[1]])
    if k == 4:
        A[:, 3] = np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
    return A


def verdict(markers: list[MarkerSurvey], tiling: Tiling,
            tolerance_m: float = DEFAULT_TOLERANCE_MM / 1000) -> Verdict:
    """What to do about the pad, naming the sheet (or marker) that is furthest off."""
    tol_mm = tolerance_m * 1000
    off = sorted((m for m in markers if m.significant(tolerance_m)), key=lambda m: -m.offset_m)
    worst_sigma = max((m.offset_sigma_m for m in markers), default=0.0)
    firm = ("" if worst_sigma * SIGNIFICANT <= tolerance_m else
            f" (sigmas up to {worst_sigma * 1000:.2f} mm: more photos, closer, make it firmer)")
    if not off:
        top = max(markers, key=lambda m: m.offset_m)
        return Verdict(True, f"the pad is as its file says: every marker within {tol_mm:g} mm "
                             f"(largest: marker {top.marker.id}, {_mm(top)}); fly with either "
                             f"file{firm}")
    # one entry per sheet (or pair of sheets across a cut), worst first
    places: dict[tuple[int, ...], list[MarkerSurvey]] = {}
    for m in off:
        key = tuple(s.number for s, share in m.sheets if share >= 1 - STRADDLE_SHARE) \
            if m.straddles else (m.sheets[0][0].number,)
        places.setdefault(key, []).append(m)
    (key, ms), rest = next(iter(places.items())), list(places.items())[1:]
    ids = ", ".join(str(m.marker.id) for m in ms)
    noun, verb = ("markers", "are") if len(ms) > 1 else ("marker", "is")
    if not tiling.tiled:
        text = (f"{noun} {ids} {verb} {_mm(ms[0])} off: the print is not what the pad file says"
                f", fly with the surveyed file")
    elif len(key) == 1:
        text = (f"{tiling.sheets[key[0] - 1].label} is {_mm(ms[0])} off ({noun} {ids}): "
                "re-tape it, or fly with the surveyed file")
    else:
        labels = " and ".join(tiling.sheets[n - 1].label for n in key)
        text = (f"{noun} {ids}, across {labels}, {verb} {_mm(ms[0])} off: re-tape them, or "
                "fly with the surveyed file")
    if ms[0].offset_m > TAPING_LIMIT_M:
        text += (f" (more than {TAPING_LIMIT_M * 1000:g} mm, more than taping explains: is it "
                 "the pad file it was printed from?)")
    if rest:
        named = [(" + ".join(f"sheet {n}" for n in k) if tiling.tiled else
                  f"marker {v[0].marker.id}") + f" {v[0].offset_m * 1000:.1f} mm"
                 for k, v in rest]
        more = len(named) - SHOWN
        text += "; also off: " + ", ".join(named[:SHOWN]) + (f" and {more} more" if more > 0
                                                             else "")
    sheets = tuple(n for k in places for n in k) if tiling.tiled else ()
    return Verdict(False, text + firm, sheets, tuple(m.marker.id for m in off))


def _mm(m: MarkerSurvey) -> str:
    return f"{m.offset_m * 1000:.1f} mm (sigma {m.offset_sigma_m * 1000:.2f} mm)"


def surveyed_pad(pad: Pad, markers: list[MarkerSurvey]) -> Pad:
    """The pad as built. Its ``tolerance_mm`` is what the survey cannot see: the printer's own
    accuracy within a marker and the survey's sigma at the marker's corners, in quadrature.
    Quiet zones shrink by what their marker moved where the pad would fail the pad file's
    checks otherwise (markers printed with their quiet zones touching)."""
    moved = {(m.marker.dictionary, m.marker.id): m.surveyed for m in markers}
    description = pad.description or f"{pad.name} pad"
    if "(surveyed)" not in description:
        description += " (surveyed)"
    built = tuple(moved[(m.dictionary, m.id)] for m in pad.markers)
    out = dataclasses.replace(pad, markers=built, description=description, source=None,
                              tolerance_m=max(m.tolerance_m for m in built))
    if _passes_checks(out):
        return out
    # Markers printed with their quiet zones just touching may now overlap by a hair: the
    # white around each is what it is on the ground, so each quiet zone gives up what its
    # marker moved (its corners' largest move), and the pad passes the checks as built.
    quiet = []
    for m in markers:
        moves = np.linalg.norm(m.surveyed.corners_pad_m() - m.marker.corners_pad_m(), axis=1)
        quiet.append(dataclasses.replace(
            m.surveyed, quiet_zone_m=max(0.0, m.marker.quiet_zone_m - float(moves.max()))))
    by_key = {(m.dictionary, m.id): m for m in quiet}
    return dataclasses.replace(out, markers=tuple(by_key[(m.dictionary, m.id)]
                                                  for m in pad.markers))


def _passes_checks(pad: Pad) -> bool:
    from vlcli.errors import InputError
    from vlcli.pad.file import pad_from_dict, pad_to_dict

    try:
        pad_from_dict(pad_to_dict(pad))
    except InputError:
        return False
    return True


def survey_section(markers: list[MarkerSurvey], adjustment: Adjustment, the_verdict: Verdict,
                   *, pad_label: str, camera_label: str, photos: list[str], tiling: Tiling,
                   tolerance_m: float, fit_scale: bool) -> dict:
    """The ``survey`` section of the surveyed pad file (fields in docs/survey-pad.md)."""

    def r(v: float, digits: int = 4) -> float:
        return round(float(v), digits)

    entries = []
    for m in markers:
        entry = {"id": m.marker.id, "dictionary": m.marker.dictionary,
                 "nominal_center_mm": [r(v * 1000) for v in m.marker.center_m],
                 "nominal_rotation_deg": r(math.degrees(m.marker.rotation_rad), 6),
                 "displacement_mm": [r(v * 1000) for v in m.displacement_m],
                 "sigma_mm": [r(v * 1000) for v in m.sigma_m],
                 "offset_mm": r(m.offset_m * 1000), "offset_sigma_mm": r(m.offset_sigma_m * 1000),
                 "rotation_change_deg": r(math.degrees(m.turn_rad), 5),
                 "rotation_sigma_deg": r(math.degrees(m.turn_sigma_rad), 5)}
        if fit_scale:
            entry["scale_change_ppm"] = r(m.scale * 1e6, 1)
            entry["scale_sigma_ppm"] = r(m.scale_sigma * 1e6, 1)
        entry["photos"] = m.photos
        entry["sheets"] = [s.number for s, _ in m.sheets]
        entries.append(entry)
    return {"surveyed_from": pad_label, "camera": camera_label, "photos": list(photos),
            "rms_px": r(adjustment.rms_px), "sigma0_px": r(adjustment.sigma0),
            "gauge": adjustment.gauge, "fit_scale": fit_scale,
            "layout": tiling.layout.describe(), "tolerance_mm": r(tolerance_m * 1000),
            "verdict": the_verdict.text, "markers": entries}
