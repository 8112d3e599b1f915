"""``vl replay`` as one call: open the input, choose the pipelines, replay, write the outputs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from vlcli import plugins
from vlcli.errors import InputError
from vlcli.replay.measure import Spec, default_jobs
from vlcli.replay.recording import Recording

DEFAULTS = {"detector": "aruco", "estimator": "joint", "filter": "none"}
# Images named by Unix time in ns put the frames 1.7e9 s from a vehicle clock that starts at
# boot: an offset of that size is real; one beyond three centuries is not.
MAX_OFFSET_S = 1e10


@dataclass(frozen=True)
class ReplayOptions:
    out: Path | None = None
    telemetry: Path | None = None
    offset_s: float | None = None
    pad: str | None = None
    camera: str | None = None
    mount: object = None  # a CameraMount
    detector: str | None = None
    estimator: str | None = None
    filter: str | None = None
    compare: tuple[str, ...] = ()
    jobs: int | None = None
    video: bool = True
    # detection in regions predicted from the frames before; None: as the flight did
    tracking: bool | None = None


def check_options(opt: ReplayOptions) -> None:
    """Refuses values no recording can have, before anything is read or written."""
    if opt.offset_s is not None and not (math.isfinite(opt.offset_s)
                                         and abs(opt.offset_s) <= MAX_OFFSET_S):
        raise InputError(f"{opt.offset_s:g} s: the clock offset must be a finite number of "
                         f"seconds within +-{MAX_OFFSET_S:g}", field="--offset-s")
    problem = opt.mount.problem() if opt.mount is not None else None
    if problem:
        raise InputError(problem, field="--mount")


def check_out(out: Path, path: Path) -> None:
    """``--out`` must lie outside the folder replayed: a flight log is never written into,
    and plots written among the images would be read as frames next time."""
    if not path.is_dir():
        return
    inside, target = path.resolve(), out.resolve()
    if target == inside or target.is_relative_to(inside):
        what = "the flight log" if (path / "meta.json").is_file() or any(path.glob("*.jsonl")) \
            else "the folder of images replayed"
        raise InputError(f"{out} is inside {what} ({path}), which replay never writes into: "
                         "give a folder outside it", field="--out")


def open_recording(path: Path, opt: ReplayOptions) -> tuple[Recording, dict | None]:
    from vlcli.replay.from_log import read_log
    from vlcli.replay.from_media import is_video, read_images, read_video

    pad = camera = None
    if opt.pad is not None:
        from vlcli.pad.resolve import resolve_pad

        pad = resolve_pad(opt.pad)
    if opt.camera is not None:
        from vlcli.camera.file import load_camera

        camera = load_camera(opt.camera)
    if not path.exists():
        raise InputError("no such file or directory", source=str(path))
    if path.is_dir() and ((path / "meta.json").is_file() or any(path.glob("*.jsonl"))):
        if opt.telemetry is not None:
            raise InputError("a vl log holds its own telemetry", field="--telemetry")
        return read_log(path, pad=pad, camera=camera, mount=opt.mount), None
    if camera is None:
        raise InputError("a video or images need the camera model they were taken with",
                         field="--camera")
    if pad is None:
        from vlcli.pad.resolve import resolve_pad

        pad = resolve_pad("aruco-8")
    from vlcli.frames import CameraMount

    mount = opt.mount or CameraMount()
    if path.is_file() and is_video(path):
        rec = read_video(path, pad, camera, mount)
    elif path.is_dir() or path.suffix.lower() == ".csv":
        rec = read_images(path, pad, camera, mount)
    else:
        raise InputError("not a vl log directory, a video, a folder of images or a CSV",
                         source=str(path))
    info = None
    if opt.telemetry is not None:
        from vlcli.replay.telemetry_log import read_telemetry

        rec.telemetry, info = read_telemetry(opt.telemetry)
        rec.used.append(f"telemetry from {opt.telemetry}: {info['attitude']} attitude and "
                        f"{info['rangefinder']} rangefinder records, {info['start_s']:.2f}-"
                        f"{info['end_s']:.2f} s")
        if "note" in info:
            rec.skipped.append(f"{opt.telemetry}: {info['note']}")
        rec.skipped.extend(f"{opt.telemetry}: {line}" for line in info.get("left_out", ()))
    else:
        rec.used.append("no telemetry: poses only (the filter needs the attitude)")
    return rec, info


def specs_for(rec: Recording, opt: ReplayOptions, registry=None) -> list[Spec]:
    """``--compare`` items each name a detector, an estimator or a filter (whichever
    registry knows the name), or DETECTOR/ESTIMATOR/FILTER; the rest from the options, then
    from what the flight ran, then the defaults."""
    registry = registry or plugins.registry()
    base = {k: getattr(opt, k) or rec.plugins.get(k) or DEFAULTS[k] for k in DEFAULTS}
    if not opt.compare:
        return [Spec(f"{base['detector']}/{base['estimator']}/{base['filter']}", **base)]
    specs = []
    for item in opt.compare:
        item = item.strip()
        if not item:
            continue
        if "/" in item:
            parts = item.split("/")
            if len(parts) != 3:
                raise InputError(f"{item!r}: give DETECTOR/ESTIMATOR/FILTER or one plugin name",
                                 field="--compare")
            chosen = dict(base, **{k: v for k, v in zip(DEFAULTS, parts) if v})
        else:
            hooks = [h for h, k in (("estimators", "estimator"), ("detectors", "detector"),
                                    ("filters", "filter")) if item in registry.names(h)]
            if not hooks:
                raise InputError(f"{item!r} is no registered detector, estimator or filter "
                                 "(see vl plugins)", field="--compare")
            key = {"estimators": "estimator", "detectors": "detector",
                   "filters": "filter"}[hooks[0]]
            chosen = dict(base, **{key: item})
        specs.append(Spec(item, **chosen))
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise InputError("a pipeline is named twice", field="--compare")
    return specs


def run_replay(path: str | Path, opt: ReplayOptions, progress=None) -> dict:
    from vlcli.replay.outputs import prepare_out, video_sink, write_outputs
    from vlcli.replay.run import replay

    path = Path(path)
    check_options(opt)
    if opt.out is not None:
        check_out(opt.out, path)
    rec, info = open_recording(path, opt)
    specs = specs_for(rec, opt)
    for s in specs:  # a bad plugin name is refused before any work
        from vlcli.pipeline.pipeline import Pipeline

        Pipeline.from_plugins(rec.pad, rec.camera, rec.mount, detector=s.detector,
                              estimator=s.estimator, filter=s.filter)
    created = opt.out is not None and not opt.out.exists()
    out = prepare_out(opt.out) if opt.out is not None else None
    jobs = opt.jobs or default_jobs()
    video = video_sink(rec, specs[0].label, out) if out is not None and opt.video else None
    try:
        result = replay(rec, specs, jobs=min(jobs, max(1, len(rec.frames) // 8)),
                        offset_s=opt.offset_s, telemetry_info=info, progress=progress,
                        on_frame=video, tracking=rec.tracking if opt.tracking is None
                        else opt.tracking,
                        video=None if video is None else video.video.preview)
    except BaseException:
        if video is not None:
            video.abort()
        if created:  # a replay that found nothing to replay leaves no empty --out behind
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    return write_outputs(result, out, video=video)
