"""Every frame's result per pipeline: ``<label>.csv`` and ``<label>.jsonl`` (full records:
detections, pose with its covariance, filtered state)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

from vlcli.atomic import atomic_write
from vlcli.land.jsonable import dumps
from vlcli.replay.run import PipelineRun


def file_label(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", label) or "pipeline"


def write_csv(path: Path, table: list[dict]) -> None:
    columns: list[str] = []
    for row in table:
        columns.extend(k for k in row if k not in columns)

    def write(p: Path) -> None:
        with open(p, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, columns)
            w.writeheader()
            for row in table:
                w.writerow({k: ("" if v is None else v) for k, v in row.items()})

    atomic_write(path, write)


def write_jsonl(path: Path, run: PipelineRun) -> None:
    def write(p: Path) -> None:
        with open(p, "w", encoding="utf-8") as f:
            for ref, res in zip(run.refs, run.results):
                f.write(dumps({"frame": res.frame_index, "t_s": res.t_capture_s,
                               "detections": list(res.detections), "pose": res.pose,
                               "accepted": res.accepted, "state": res.state,
                               "compute_s": res.compute_s, "reason": res.reason}) + "\n")

    atomic_write(path, write)
