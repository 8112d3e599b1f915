"""One trial on a worker: the lockstep landing (``land_sim``) through the camera, then, with a
baseline, again truth-fed on the same seed; one row with its conditions and every figure of
both summaries. A flight that raises is a row with its error, never a lost trial.

Everything a worker needs travels in the :class:`Task` (the scenario already built), so a
Dask worker needs vl installed and nothing else of the client's."""

from __future__ import annotations

import dataclasses
import functools
import io
import os
import socket
import tarfile
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

# the summary's figures a row keeps, per flight (the baseline's with "baseline_" in front)
FIGURES = ("landed", "touchdown_error_m", "touchdown_north_m", "touchdown_east_m", "on_pad",
           "contact_speed_mps", "duration_s",
           "frames", "fixes", "targets_sent", "landing_targets_received", "vision_sent",
           "vision_received", "latency_ms_median", "pipeline_ms_median", "outcome", "state",
           "mode", "error")
# measured on the worker's wall clock: the only columns that differ between two runs
TIMING = ("pipeline_ms_median", "baseline_pipeline_ms_median", "wall_s", "worker")


@dataclass(frozen=True)
class Task:
    trial: int
    conditions: dict
    scenario: object  # vlcli.sim.scenario.Scenario
    start_height_m: float
    detector: str = "aruco"
    estimator: str = "joint"
    filter: str = "none"
    strategy: str = "precland"
    controller_config: dict = dataclasses.field(default_factory=dict)
    baseline: bool = False
    config: dict = dataclasses.field(default_factory=dict)  # the recorder's (a log's config)


def run_trial(task: Task) -> dict:
    """The trial's row."""
    _one_thread()
    start = time.perf_counter()
    row = dict(task.conditions)
    row.update(_fly(task, truth_fed=False, prefix=""))
    if task.baseline:
        row.update(_fly(task, truth_fed=True, prefix="baseline_"))
    row["wall_s"] = round(time.perf_counter() - start, 3)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def fly_logged(task: Task) -> tuple[int, dict, bytes]:
    """The camera flight again, recorded as ``vl land`` records (for ``vl replay``): (trial,
    figures, the log directory as tar bytes)."""
    from vlcli.land.events import Sinks
    from vlcli.land.recorder import Recorder

    _one_thread()
    with tempfile.TemporaryDirectory(prefix="vl-campaign-") as tmp:
        log = Path(tmp) / "log"
        recorder = Recorder(log, sim=True, config=task.config, pad=None,
                            camera=_scenario_camera(task.scenario), frame_format="jpg")
        sinks = Sinks(recorder)
        try:
            figures = _fly(task, truth_fed=False, prefix="", sinks=sinks)
        finally:
            sinks.close()
        buffer = io.BytesIO()
        with tarfile.open(fileobj=buffer, mode="w") as tar:
            tar.add(log, arcname=".")
        return task.trial, figures, buffer.getvalue()


def _fly(task: Task, *, truth_fed: bool, prefix: str, sinks=None) -> dict:
    from vlcli.land.events import Sinks
    from vlcli.land.sim_run import land_sim

    try:
        summary = land_sim(task.scenario, sinks if sinks is not None else Sinks(),
                           start_height_m=task.start_height_m, detector=task.detector,
                           estimator=task.estimator, filter=task.filter,
                           strategy=task.strategy, truth_fed=truth_fed,
                           controller_config=dict(task.controller_config))
    except Exception as exc:  # the row says what went wrong; the campaign goes on
        summary = getattr(exc, "summary", None) or {}
        summary = {**summary, "error": f"{type(exc).__name__}: {exc}"}
    return {prefix + key: summary.get(key) for key in FIGURES}


def _scenario_camera(scenario):
    from vlcli.sim.camera_source import scenario_camera

    return scenario_camera(scenario)


def _one_thread() -> None:
    import cv2

    cv2.setNumThreads(1)  # one trial a core: the figures (and the pool) assume it
    _malloc_as_usual()


# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_BYTES = 32 * 2**20  # glibc's own ceiling for its dynamic threshold (64-bit)


@functools.cache
def _malloc_as_usual() -> None:
    """A Dask nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which turns off
    glibc's dynamic mmap threshold: every array over 128 KB (a frame is several MB) is then
    mapped and unmapped afresh, page faults and all, and a full-size trial runs 2.2x slower
    in the worker than in a process of its own (docs/performance.md, "Campaign engines").
    Large allocations are kept on the heap again, in any process a trial runs in."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)
        libc.mallopt(_M_TRIM_THRESHOLD, 4 * _MMAP_THRESHOLD_BYTES)
    except (OSError, AttributeError):  # not glibc (macOS, musl): nothing to undo
        pass
