"""The campaign's rows on disk, written as each trial finishes: ``rows.csv`` gets one line
(flushed) per trial, ``rows.parquet`` is rewritten whole (atomically, at most every few
seconds and at the end). A trial id is written once: a trial a retried or rescheduled task
delivers again is dropped here. ``rows.csv`` is what ``--resume`` reads back."""

from __future__ import annotations

import csv
import math
import os
import time
from pathlib import Path

from vlcli.atomic import atomic_write
from vlcli.campaign.spec import CONDITIONS
from vlcli.campaign.trial import FIGURES
from vlcli.errors import InputError

INTS = {"trial", "seed", "frames", "fixes", "targets_sent", "landing_targets_received",
        "vision_sent", "vision_received"}
BOOLS = {"landed", "on_pad"}
STRINGS = {"world", "outcome", "state", "mode", "error", "worker"}


def _conditions_columns() -> list[str]:
    out = ["trial", "seed"]
    for name in CONDITIONS:
        out.append(name)
        if name == "offset_m":
            out += ["bearing_deg", "pad_north_m", "pad_east_m"]
    return out + ["world"]


COLUMNS = (_conditions_columns() + list(FIGURES) + [f"baseline_{f}" for f in FIGURES]
           + ["wall_s", "worker"])


def _kind(column: str) -> str:
    base = column.removeprefix("baseline_")
    return ("int" if base in INTS else "bool" if base in BOOLS
            else "str" if base in STRINGS else "float")


def _parse(column: str, text: str):
    if text == "":
        return None
    kind = _kind(column)
    if kind == "int":
        return int(text)
    if kind == "bool":
        return text == "True"
    if kind == "str":
        return text
    return float(text)


class RowStore:
    """The rows of one campaign directory; ``resume``: the rows already there are kept (those
    with an error are dropped, to be flown again)."""

    PARQUET_EVERY_S = 5.0

    def __init__(self, out: Path, *, resume: bool = False):
        self.out = Path(out)
        self.csv_path = self.out / "rows.csv"
        self.parquet_path = self.out / "rows.parquet"
        self.rows: dict[int, dict] = {}
        if resume and self.csv_path.exists():
            for row in read_rows(self.csv_path):
                if not row.get("error"):
                    self.rows[row["trial"]] = row
        # the kept rows, then one line per trial as it finishes
        atomic_write(self.csv_path, self._write_all)
        self._file = open(self.csv_path, "a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._file, COLUMNS, extrasaction="ignore")
        self._parquet_at = 0.0
        self.write_parquet()

    def _write_all(self, path: Path) -> None:
        with open(path, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, COLUMNS, extrasaction="ignore")
            w.writeheader()
            for trial in sorted(self.rows):
                w.writerow(_cells(self.rows[trial]))

    def add(self, row: dict) -> bool:
        """Writes ``row`` unless its trial is written already; whether it was."""
        if row["trial"] in self.rows:
            return False
        self.rows[row["trial"]] = row
        self._writer.writerow(_cells(row))
        self._file.flush()
        os.fsync(self._file.fileno())
        if time.monotonic() - self._parquet_at >= self.PARQUET_EVERY_S:
            self.write_parquet()
        return True

    def write_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {"int": pa.int64(), "bool": pa.bool_(), "str": pa.string(),
                 "float": pa.float64()}
        schema = pa.schema([(c, types[_kind(c)]) for c in COLUMNS])
        rows = [self.rows[t] for t in sorted(self.rows)]
        table = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows],
                                     schema=schema)
        atomic_write(self.parquet_path, lambda p: pq.write_table(table, p))
        self._parquet_at = time.monotonic()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
            self.write_parquet()

    def sorted_rows(self) -> list[dict]:
        return [self.rows[t] for t in sorted(self.rows)]


def _cells(row: dict) -> dict:
    out = {}
    for column in COLUMNS:
        value = row.get(column)
        if isinstance(value, float) and not math.isfinite(value):
            value = None
        out[column] = "" if value is None else value
    return out


def read_rows(path: Path) -> list[dict]:
    """The rows of a ``rows.csv``; a line cut short (the process killed mid-write) is
    dropped."""
    rows = []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                return []
            if header != COLUMNS:
                raise InputError("not a campaign's rows (or written by another vl version)",
                                 source=str(path))
            for cells in reader:
                if len(cells) != len(header):
                    continue
                try:
                    rows.append({c: _parse(c, v) for c, v in zip(header, cells)})
                except ValueError:
                    continue
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(path)) from None
    return rows
