"""``vl survey-pad``'s core: photos, the pad file and the camera file in; the surveyed pad file
written (whole or not at all) and what was found returned. Every input is checked before any
work that depends on it, each problem named with its file and field."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vlcli import plugins
from vlcli.atomic import same_file
from vlcli.camera import CameraModel, with_image_size
from vlcli.errors import InputError, VlError
from vlcli.pad import Pad
from vlcli.pipeline.inputs import Item, expand, read
from vlcli.survey.adjust import Adjustment, Observation, adjust, bodies_of
from vlcli.survey.observe import Photo, observe
from vlcli.survey.report import (
    DEFAULT_TOLERANCE_MM,
    MarkerSurvey,
    Verdict,
    marker_surveys,
    survey_section,
    surveyed_pad,
    verdict,
)
from vlcli.survey.sheets import Tiling, tiling

MIN_PHOTOS = 3  # fewer leave no redundancy to check a camera pose against
MIN_VIEWS = 2  # photos each marker must be seen whole in
MAX_RMS_PX = 5.0  # beyond this the photos do not show this pad through this camera

Progress = Callable[[str, int, int], None]  # (what, done, in all)


@dataclass(frozen=True)
class PhotoFit:
    name: str
    marker_ids: tuple[int, ...]
    rms_px: float | None  # None: left out (no pad marker found)


@dataclass(frozen=True)
class Survey:
    pad: Pad  # as its file says
    surveyed: Pad  # as built
    markers: tuple[MarkerSurvey, ...]
    photos: tuple[PhotoFit, ...]
    adjustment: Adjustment
    verdict: Verdict
    tiling: Tiling
    output: Path
    section: dict  # the surveyed file's ``survey`` section
    notes: tuple[str, ...] = field(default=())

    def to_json(self) -> dict:
        """The JSON object documented in docs/survey-pad.md."""
        return {"output": str(self.output), "pad": self.section["surveyed_from"],
                "camera": self.section["camera"], "ok": self.verdict.ok,
                "verdict": self.verdict.text, "sheets_to_fix": list(self.verdict.sheets),
                "markers_off": list(self.verdict.markers),
                "rms_px": self.section["rms_px"], "sigma0_px": self.section["sigma0_px"],
                "gauge": self.section["gauge"], "layout": self.section["layout"],
                "tolerance_mm": self.section["tolerance_mm"],
                "photos": [{"image": p.name, "marker_ids": list(p.marker_ids),
                            "rms_px": None if p.rms_px is None else round(p.rms_px, 4)}
                           for p in self.photos],
                "markers": self.section["markers"], "notes": list(self.notes)}


def survey_pad(images: list[str], *, pad: str, camera: str, output: str | Path | None = None,
               page: str = "a4", margin_mm: float | None = None,
               overlap_mm: float | None = None, tolerance_mm: float = DEFAULT_TOLERANCE_MM,
               reference_marker: int | None = None, fit_scale: bool = False,
               detector: str = "aruco", progress: Progress | None = None,
               registry: plugins.Registry | None = None) -> Survey:
    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad

    registry = registry or plugins.registry()
    if not math.isfinite(tolerance_mm) or tolerance_mm <= 0:
        raise InputError(f"{tolerance_mm!r} must be a number of millimetres above 0",
                         field="--tolerance-mm")
    the_pad = resolve_pad(pad, registry)
    if not the_pad.markers:
        raise InputError(f"pad {the_pad.name!r} has no ArUco/AprilTag markers to survey",
                         field="--pad")
    cam = load_camera(camera)
    out = _output_path(output, the_pad)
    bodies = bodies_of(the_pad.markers)
    reference = _reference(bodies, the_pad, reference_marker)
    layout = tiling(the_pad, page, margin_mm, overlap_mm)
    inputs = expand(images)
    if len(inputs) < MIN_PHOTOS and not any(i.video for i in inputs):  # a video: its frames
        raise InputError(f"{len(inputs)} photo(s) given: a survey needs at least {MIN_PHOTOS} "
                         "(6 or more, from different sides, make a firm one)")
    notes: list[str] = []
    checked = _checked(read(inputs), cam, camera, notes)
    first = next(checked)
    cam = first[1]

    def items() -> Iterator[Item]:
        yield first[0]
        for item, _ in checked:
            yield item

    detected = observe(items(), the_pad, cam, detector=detector, total=len(inputs),
                       progress=None if progress is None else
                       lambda done, total: progress("detecting", done, total),
                       registry=registry)
    used = [p for p in detected if p.pose is not None]
    for p in detected:
        if p.pose is None:
            notes.append(f"{p.name}: no pad marker found: left out")
    if len(used) < MIN_PHOTOS:
        raise InputError(f"the pad was found in {len(used)} of {len(detected)} photo(s): a "
                         f"survey needs at least {MIN_PHOTOS} (6 or more make a firm one)")
    observations, seen = _observations(used, bodies)
    _check_views(bodies, used, observations)
    if progress is not None:
        progress("adjusting", 0, 1)
    adjustment = adjust(cam, bodies, observations, [p.pose for p in used], fit_scale=fit_scale,
                        reference=reference)
    if progress is not None:
        progress("adjusting", 1, 1)
    if adjustment.rms_px > MAX_RMS_PX:
        raise InputError(f"the photos do not fit pad {the_pad.name!r} seen through camera "
                         f"{camera}: their corners are {adjustment.rms_px:.1f} px RMS from it "
                         f"even with every marker free (at most {MAX_RMS_PX:g}): is it the right "
                         "pad file, and the camera file of the camera that took them?")
    markers = marker_surveys(the_pad, bodies, adjustment, seen, layout)
    tolerance_m = tolerance_mm / 1000
    the_verdict = verdict(markers, layout, tolerance_m)
    built = surveyed_pad(the_pad, markers)
    section = survey_section(markers, adjustment, the_verdict,
                             pad_label=the_pad.source or the_pad.name, camera_label=str(camera),
                             photos=[p.name for p in used], tiling=layout,
                             tolerance_m=tolerance_m, fit_scale=fit_scale)
    _write(out, built, section)
    fits = _photo_fits(detected, used, observations, adjustment)
    return Survey(the_pad, built, tuple(markers), fits, adjustment, the_verdict, layout, out,
                  section, tuple(notes))


def _output_path(output, pad: Pad) -> Path:
    path = Path(output) if output is not None else Path(f"{pad.name}-surveyed.yaml")
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise InputError("the surveyed pad file must be a .yaml file", source=str(path),
                         field="--output")
    if pad.source is not None and same_file(pad.source, path):
        raise InputError("is the pad file being surveyed: write the surveyed pad beside it, "
                         "under another name (the nominal file is kept)", source=str(path),
                         field="--output")
    if path.is_dir():
        raise InputError("is a directory", source=str(path), field="--output")
    if not (path.parent if str(path.parent) else Path(".")).is_dir():
        raise InputError(f"no such directory {str(path.parent)!r}", source=str(path),
                         field="--output")
    return path


def _reference(bodies, pad: Pad, marker_id: int | None) -> int | None:
    if marker_id is None:
        return None
    for b, body in enumerate(bodies):
        if marker_id in body.ids:
            return b
    ids = ", ".join(str(m.id) for m in pad.markers)
    raise InputError(f"{marker_id} is not a marker of pad {pad.name!r} (its markers: {ids})",
                     field="--reference-marker")


def _checked(items: Iterable[Item], camera: CameraModel, label: str,
             notes: list[str]) -> Iterator[tuple[Item, CameraModel]]:
    """Each readable photo of the camera's size, with the camera (given its size by the first
    photo when its file has none); the first unreadable or wrong-sized one is an error."""
    for item in items:
        if item.error is not None:
            raise InputError(item.error, source=item.name)
        h, w = item.image.shape[:2]
        if not camera.size_known:
            camera, note = with_image_size(camera, (w, h), item.name, label)
            notes.append(note)
        if (w, h) != camera.size:
            raise InputError(f"the photo is {w}x{h} px but the camera file {label} is for "
                             f"{camera.width_px}x{camera.height_px} px: every photo must be "
                             "taken at the calibrated size, uncropped", source=item.name)
        yield item, camera


def _observations(photos: list[Photo], bodies) -> tuple[list[Observation], dict]:
    body_of = {(m.dictionary, m.id): (b, m) for b, body in enumerate(bodies)
               for m in body.markers}
    observations, seen = [], {}
    for j, photo in enumerate(photos):
        for d in photo.detections:
            key = (d.dictionary, d.marker_id)
            if key not in body_of:
                continue
            b, marker = body_of[key]
            observations.append(Observation(j, b, marker, np.asarray(d.corners_px, float)))
            seen[key] = seen.get(key, 0) + 1
    return observations, seen


def _check_views(bodies, photos: list[Photo], observations: list[Observation]) -> None:
    """Every body seen whole in at least MIN_VIEWS photos (a nested marker counts for the
    marker it is printed in)."""
    views = [set() for _ in bodies]
    for o in observations:
        views[o.body].add(o.photo)
    short = []
    for body, photos_of in zip(bodies, views):
        if len(photos_of) < MIN_VIEWS:
            named = "marker " + "/".join(str(i) for i in body.ids)
            where = (" (" + ", ".join(photos[j].name for j in sorted(photos_of)) + ")"
                     if photos_of else "")
            short.append(f"{named} in {len(photos_of)}{where}")
    if short:
        raise InputError(f"every marker must be seen whole in at least {MIN_VIEWS} photos, "
                         f"but {'; '.join(short)}: take more photos that show them")


def _photo_fits(detected: list[Photo], used: list[Photo], observations, adjustment):
    index = {id(p): j for j, p in enumerate(used)}
    out = []
    for p in detected:
        j = index.get(id(p))
        if j is None:
            out.append(PhotoFit(p.name, (), None))
            continue
        rows = [i for i, o in enumerate(observations) if o.photo == j]
        res = adjustment.residuals_px[rows]
        out.append(PhotoFit(p.name, tuple(observations[i].marker.id for i in rows),
                            float(np.sqrt(np.mean(np.sum(res ** 2, axis=2))))))
    return tuple(out)


def _write(path: Path, pad: Pad, section: dict) -> None:
    """The surveyed pad file: the pad file's format with a ``survey`` section, read back
    through the loader before it replaces anything."""
    import yaml

    from vlcli.atomic import atomic_write
    from vlcli.pad.file import pad_from_dict, pad_to_dict

    data = pad_to_dict(pad)
    data["survey"] = section
    try:
        pad_from_dict(data, source=str(path))
    except InputError as exc:
        raise VlError(f"the surveyed pad does not pass the pad file's checks, so it was not "
                      f"written: {exc}") from None
    text = (f"# vl pad file (docs/pads.md), surveyed by vl survey-pad (docs/survey-pad.md).\n"
            f"# {section['verdict']}\n# Lengths in millimetres, angles in degrees.\n"
            + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100))
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
