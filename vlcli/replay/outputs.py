"""Everything a replay writes into ``--out DIR``."""

from __future__ import annotations

from pathlib import Path

from vlcli.errors import InputError
from vlcli.replay import plots
from vlcli.replay.metrics import rows, summary
from vlcli.replay.report import write_report
from vlcli.replay.run import Replay
from vlcli.replay.tables import file_label, write_csv, write_jsonl


def prepare_out(out: Path) -> Path:
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", source=str(out), field="--out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create: {exc.strerror}", source=str(out),
                         field="--out") from None
    return out


def tables_of(result: Replay) -> dict[str, list[dict]]:
    return {run.spec.label: rows(run, result.recording.flight) for run in result.runs}


def write_outputs(result: Replay, out: Path | None, *, video: bool = True) -> dict:
    """The summary (with ``outputs``: the files written)."""
    tables = tables_of(result)
    s = summary(result, tables)
    if out is None:
        return s
    written: dict[str, str] = {}
    video_job = _start_video(result, out) if video else None  # beside the tables and plots
    for run in result.runs:
        name = file_label(run.spec.label)
        write_csv(out / f"{name}.csv", tables[run.spec.label])
        write_jsonl(out / f"{name}.jsonl", run)
        written[f"{run.spec.label}.csv"] = str(out / f"{name}.csv")
    pngs = [("position and yaw against time", out / "trajectory.png")]
    plots.trajectory(pngs[0][1], tables, s["events"])
    if plots.error_vs_height(out / "error_vs_height.png", tables):
        pngs.append(("error against height", out / "error_vs_height.png"))
    plots.latency(out / "latency.png", tables, result.recording.latency)
    pngs.append(("latency over the flight", out / "latency.png"))
    written.update({p.name: str(p) for _, p in pngs})
    if video_job is not None:
        thread, box = video_job
        thread.join()
        if box.get("error"):
            s["skipped"].append(f"annotated video: {box['error']}; not written")
        elif box.get("frames"):
            written["annotated.mp4"] = str(out / "annotated.mp4")
    s["outputs"] = written
    write_report(out / "report.html", s, pngs)
    written["report.html"] = str(out / "report.html")
    return s


def _start_video(result: Replay, out: Path):
    """The annotated video in a thread (OpenCV's decoding, drawing and encoding let go of the
    GIL, so it runs beside the plots); ``(thread, box)``, box filled with frames or error."""
    import threading

    from vlcli.replay.video import write_video

    first = result.runs[0]
    times = [r.t_s for r in first.refs]
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and \
        times[-1] > times[0] else 10.0
    box: dict = {}

    def work() -> None:
        try:
            box["frames"] = write_video(out / "annotated.mp4", first, result.recording.camera,
                                        result.recording.pad, fps)
        except (OSError, ValueError) as exc:
            box["error"] = str(exc)

    thread = threading.Thread(target=work, name="vl-replay-video", daemon=True)
    thread.start()
    return thread, box
