"""Everything a replay writes into ``--out DIR``."""

from __future__ import annotations

from pathlib import Path

from vlcli.errors import InputError
from vlcli.replay import plots
from vlcli.replay.metrics import rows, summary
from vlcli.replay.report import write_report
from vlcli.replay.recording import Recording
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


def write_outputs(result: Replay, out: Path | None, *, video: "VideoSink | None" = None
                  ) -> dict:
    """The summary (with ``outputs``: the files written). ``video``: the annotated video the
    replay drew its frames into (:func:`video_sink`), closed here."""
    tables = tables_of(result)
    s = summary(result, tables)
    if out is None:
        return s
    written: dict[str, str] = {}
    for run in result.runs:
        name = file_label(run.spec.label)
        write_csv(out / f"{name}.csv", tables[run.spec.label])
        write_jsonl(out / f"{name}.jsonl", run)
        for suffix in (".csv", ".jsonl"):
            written[name + suffix] = str(out / (name + suffix))
    pngs = [("position and yaw against time", out / "trajectory.png")]
    plots.trajectory(pngs[0][1], tables, s["events"])
    if plots.error_vs_height(out / "error_vs_height.png", tables):
        pngs.append(("error against height", out / "error_vs_height.png"))
    plots.latency(out / "latency.png", tables, result.recording.latency)
    pngs.append(("latency over the flight", out / "latency.png"))
    written.update({p.name: str(p) for _, p in pngs})
    if video is not None:
        frames = video.finish()
        if video.error:
            s["skipped"].append(f"annotated video: {video.error}; not written")
        elif frames:
            written["annotated.mp4"] = str(video.video.path)
    s["outputs"] = written
    write_report(out / "report.html", s, pngs)
    written["report.html"] = str(out / "report.html")
    return s


class VideoSink:
    """The replay's ``on_frame`` for the annotated video: a frame that cannot be written
    stops the video (the error is kept for the summary), never the replay."""

    def __init__(self, video):
        self.video = video
        self.error: str | None = None

    def __call__(self, result, preview) -> None:
        if self.error is not None or preview is None:
            return
        import cv2

        try:
            self.video.add(result, preview)
        except (OSError, ValueError, cv2.error) as exc:
            self.error = str(exc)
            self.video.abort()

    def finish(self) -> int:
        """Frames written (0 after an error)."""
        if self.error is not None:
            return 0
        try:
            return self.video.close()
        except OSError as exc:
            self.error = str(exc)
            self.video.abort()
            return 0

    def abort(self) -> None:
        self.video.abort()


def video_sink(recording: Recording, label: str, out: Path) -> VideoSink:
    """The annotated video of the first pipeline, ``out/annotated.mp4``, at the recording's
    frame rate."""
    from vlcli.replay.video import AnnotatedVideo

    times = [r.t_s for r in recording.frames]
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and \
        times[-1] > times[0] else 10.0
    return VideoSink(AnnotatedVideo(out / "annotated.mp4", recording.camera, recording.pad, fps,
                                    label))
