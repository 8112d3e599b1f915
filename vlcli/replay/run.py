"""One replay: a :class:`Recording` through one or more pipelines.

Detection and estimation run in parallel over frames (:mod:`.measure`); each pipeline's
filter then takes the frames in capture order through
:meth:`vlcli.pipeline.pipeline.Pipeline.fuse`, exactly as ``vl land`` runs them
(``Pipeline.process`` is ``fuse(measure(...))``). A video with a telemetry log and no
``offset_s`` takes one extra pass: poses without the attitude prior, the clock offset from
them (:mod:`.align`), then the estimates again with the prior (detections reused).

The filters take each chunk of frames as soon as it is measured, so a caller's ``on_frame``
(the annotated video) works beside the workers instead of after them."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from vlcli.errors import InputError
from vlcli.pipeline.pipeline import FrameResult, Measured, Pipeline
from vlcli.replay.align import Alignment, align
from vlcli.replay.measure import Job, Measurer, Spec, WrongSize, chunks
from vlcli.replay.recording import FrameRef, Inputs, Recording

MAX_GAP_S = 0.1  # telemetry further than this from a frame is not its attitude


@dataclass
class PipelineRun:
    spec: Spec
    refs: list[FrameRef] = field(default_factory=list)
    inputs: list[Inputs] = field(default_factory=list)
    results: list[FrameResult] = field(default_factory=list)


@dataclass
class Replay:
    recording: Recording
    runs: list[PipelineRun]
    offset_s: float = 0.0
    alignment: Alignment | None = None
    wall_s: float = 0.0
    measure_s: float = 0.0
    frames_unread: int = 0
    frames_wrong_size: int = 0


def replay(rec: Recording, specs: list[Spec], *, jobs: int = 1, offset_s: float | None = None,
           telemetry_info: dict | None = None, progress=None, on_frame=None,
           video: tuple | None = None, tracking: bool = False) -> Replay:
    """``progress(done, total)`` after each chunk of frames; ``on_frame(result, preview)`` for
    each replayed frame of the first pipeline, in order, with its video frame as the worker
    drew it when ``video`` (:attr:`vlcli.replay.video.AnnotatedVideo.preview`) is given
    (:meth:`vlcli.replay.measure.Measurer.stream`), else None."""
    start = time.perf_counter()
    refs = list(rec.frames)
    auto = rec.kind != "log" and rec.telemetry is not None and offset_s is None
    total = len(refs) * (2 if auto else 1)
    done = [0]

    def step(n: int) -> None:
        done[0] += n
        if progress is not None:
            progress(done[0], total)

    out = Replay(rec, [PipelineRun(s) for s in specs])
    with Measurer(rec.pad, rec.camera, rec.mount, specs, jobs, tracking) as measurer:
        if progress is not None:
            progress(0, total)
        given = None
        if auto:
            first = measurer.measure(chunks([Job(r) for r in refs]), step)
            out.alignment = _align(refs, first[0], rec, telemetry_info or {})
            offset_s = out.alignment.offset_s if out.alignment is not None else 0.0
            given = [tuple(m.detections if isinstance(m, Measured) else () for m in per)
                     for per in zip(*first)]
        out.offset_s = float(offset_s or 0.0)
        if rec.kind != "log" and out.offset_s:
            refs = [FrameRef(r.index, r.t_s + out.offset_s, r.path, r.video, r.video_frame,
                             r.truth) for r in refs]
        inputs = [_inputs(rec, r) for r in refs]
        _overlap_note(rec, refs, inputs, telemetry_info)
        jobs_ = [Job(r, i.attitude, None if given is None else given[k], i.velocity_ned_mps)
                 for k, (r, i) in enumerate(zip(refs, inputs))]
        pipelines = [Pipeline.from_plugins(rec.pad, rec.camera, rec.mount,
                                           detector=s.detector, estimator=s.estimator,
                                           filter=s.filter) for s in specs]
        video = video if on_frame is not None else None
        unread = set()
        wrong: dict[int, WrongSize] = {}
        k = 0
        t0 = time.perf_counter()
        for part, got, previews in measurer.stream(chunks(jobs_), video):
            for j, per_spec in enumerate(got):
                ref, inp = refs[k], inputs[k]
                k += 1
                if per_spec[0] is None:
                    unread.add(ref.index)
                    continue
                if isinstance(per_spec[0], WrongSize):
                    wrong[ref.index] = per_spec[0]
                    continue
                for pipeline, run, m in zip(pipelines, out.runs, per_spec):
                    run.refs.append(ref)
                    run.inputs.append(inp)
                    run.results.append(pipeline.fuse(m, inp.attitude, inp.rangefinder_m,
                                                      inp.velocity_ned_mps))
                if on_frame is not None:
                    on_frame(out.runs[0].results[-1], previews[j] if previews else None)
            step(len(part))
        out.measure_s = time.perf_counter() - t0
    out.frames_unread = len(unread)
    out.frames_wrong_size = len(wrong)
    if unread:
        rec.skipped.append(f"{len(unread)} frames could not be read (e.g. frame "
                           f"{min(unread)}): skipped")
    if wrong:
        rec.skipped.append(_wrong_size_note(rec, wrong))
    if not out.runs or not out.runs[0].results:
        if wrong:
            raise InputError(f"no frame can be replayed: {_wrong_size_note(rec, wrong)}; give "
                             "the camera model they were taken with (--camera)",
                             source=rec.name)
        raise InputError("not one frame could be read", source=rec.name)
    out.wall_s = time.perf_counter() - start
    return out


def _wrong_size_note(rec: Recording, wrong: dict[int, WrongSize]) -> str:
    first = min(wrong)
    w, h = rec.camera.size
    n = len(wrong)
    return (f"{n} frame{'s are' if n != 1 else ' is'} not the camera model's {w}x{h} px "
            f"(e.g. frame {first}: {wrong[first].width_px}x{wrong[first].height_px} px): "
            "not replayed, its intrinsics do not hold for them")


def _inputs(rec: Recording, ref: FrameRef) -> Inputs:
    if rec.inputs:
        return rec.inputs.get(ref.index, Inputs())
    if rec.telemetry is None:
        return Inputs()
    att = rec.telemetry.attitude_at(ref.t_s, vehicle_clock=True, max_gap_s=MAX_GAP_S)
    rng = rec.telemetry.rangefinder_at(ref.t_s, vehicle_clock=True, max_gap_s=MAX_GAP_S)
    return Inputs(att, rng.distance_m if rng is not None and rng.in_range else None)


def _align(refs, measured, rec: Recording, info: dict) -> Alignment | None:
    pairs = [(r.t_s, m.pose) for r, m in zip(refs, measured)
             if isinstance(m, Measured) and m.pose]
    atts = info.get("attitudes") or []
    found = None
    if pairs and atts:
        found = align(np.array([t for t, _ in pairs]), [p for _, p in pairs], rec.mount,
                      np.array([a.time_boot_s for a in atts]),
                      np.array([[a.roll_rad, a.pitch_rad, a.yaw_rad] for a in atts]))
    if found is None:
        rec.skipped.append("the clock offset could not be found from the motion (too few "
                           "frames with a pose inside the telemetry's span): offset 0 s "
                           "assumed; give --offset-s")
    else:
        rec.used.append(found.how)
    return found


def _overlap_note(rec: Recording, refs, inputs, info: dict | None) -> None:
    if rec.kind == "log" or rec.telemetry is None:
        return
    without = sum(1 for i in inputs if i.attitude is None)
    if not without:
        rec.used.append("attitude for every frame from the telemetry log")
        return
    span = ""
    if info and "start_s" in info:
        span = (f"the telemetry covers {info['start_s']:.2f}-{info['end_s']:.2f} s, the "
                f"frames {refs[0].t_s:.2f}-{refs[-1].t_s:.2f} s (vehicle clock); ")
    rec.skipped.append(f"{span}{without} of {len(inputs)} frames have no attitude within "
                       f"{MAX_GAP_S:g} s: replayed without it (the filter refuses their "
                       "poses)")
