"""Reading a log directory that :class:`vlcli.land.recorder.Recorder` wrote (docs/logs.md),
also one cut short by a crash or a kill: what is whole is read, what is not is skipped and
listed in :attr:`Log.problems`, never raised. Malformed lines are counted per file and listed
by number in one line each; frame files are read only from inside the log directory.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from vlcli.errors import InputError
from vlcli.land.jsonable import from_json
from vlcli.land.events import Event
from vlcli.land.recorder import FORMAT, VERSION
from vlcli.types import Frame


@dataclass(frozen=True)
class Record:
    """One line of a stream: when it was recorded (vehicle clock, s) and what."""

    t_s: float
    value: Any
    line: int = field(default=0, compare=False)  # its line number in the stream's file


@dataclass(frozen=True)
class FrameEntry:
    """One line of frames.jsonl: a frame written (``path``) or dropped (``dropped``)."""

    index: int
    t_s: float  # capture time, vehicle clock
    path: Path | None
    dropped: str | None = None
    truth: dict = field(default_factory=dict, compare=False)


class Log:
    """An open log directory; a missing or foreign one raises :class:`InputError`."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._problems: list[str] = []
        self._malformed: dict[str, set[int]] = {}  # file name -> line numbers
        self._missing: dict[int, str] = {}  # line -> file listed, not on disk
        self._outside: dict[int, str] = {}  # line -> file outside the log directory
        if not self.path.is_dir():
            raise InputError("no such log directory" if not self.path.exists()
                             else "not a directory", source=str(self.path))
        self.meta = self._json("meta.json")
        if self.meta is None:
            if not any(self.path.glob("*.jsonl")) and not (self.path / "frames").is_dir():
                raise InputError("not a vl log directory (no meta.json, no streams)",
                                 source=str(self.path))
            self._problem("meta.json is missing; reading the streams anyway")
            self.meta = {}
        elif self.meta.get("format") != FORMAT:
            raise InputError(f"not a vl log (format {self.meta.get('format')!r})",
                             source=str(self.path / "meta.json"))
        else:
            version = self.meta.get("version", VERSION)
            if isinstance(version, float) and version.is_integer():
                version = int(version)
            if isinstance(version, bool) or not isinstance(version, int) or version < 1:
                raise InputError(f"{version!r} is not a log format version (a whole number "
                                 "from 1)", source=str(self.path / "meta.json"), field="version")
            if version > VERSION:
                raise InputError(f"log format version {version} is newer than this vl reads "
                                 f"({VERSION}); upgrade vl", source=str(self.path / "meta.json"))
        self.config: dict = self._json("config.json") or {}
        self.end: dict | None = self._json("end.json")
        if self.end is None:
            self._problem("the run did not finish cleanly (no end.json): killed or crashed; "
                          "reading what was written")
        self._cache: dict[str, list[Record]] = {}

    @property
    def problems(self) -> list[str]:
        """One line each: what was skipped and why; malformed lines as one line per file."""
        out = list(self._problems)
        for one, many, entries, done in (
                ("listed frame file is missing", "listed frame files are missing",
                 self._missing, "skipped"),
                ("entry names a file outside the log directory",
                 "entries name files outside the log directory", self._outside, "not read")):
            if entries:
                what = one if len(entries) == 1 else many
                out.append(f"frames.jsonl: {len(entries)} {what} ({line_list(list(entries))}; "
                           f"e.g. {entries[min(entries)]}); {done}")
        for name, numbers in self._malformed.items():
            n = len(numbers)
            out.append(f"skipped {n} malformed line{'s' if n != 1 else ''} in {name} "
                       f"({line_list(sorted(numbers))})")
        return out

    def malformed(self, stream: str, line: int) -> None:
        """Counts line ``line`` of ``<stream>.jsonl`` as malformed (a reader found its value
        is not what the stream holds)."""
        self._malformed.setdefault(f"{stream}.jsonl", set()).add(line)

    @property
    def complete(self) -> bool:
        """True when the recorder closed the log (it was not cut short)."""
        return self.end is not None

    @property
    def sim(self) -> bool:
        return bool(self.meta.get("sim"))

    def streams(self) -> list[str]:
        """The JSON-lines streams present (``events``, ``telemetry``...), frames excluded."""
        return sorted(p.stem for p in self.path.glob("*.jsonl") if p.stem != "frames")

    def read(self, stream: str, *, decode: bool = True,
             valid: Callable[[Any], bool] | None = None) -> list[Record]:
        """Every whole line of ``<stream>.jsonl`` in order; [] when the stream is absent.
        With ``decode``, dataclasses come back as themselves (:func:`vlcli.land.jsonable.from_json`).
        ``valid``: what a value of this stream must be; lines whose value is not are left out
        and counted as malformed."""
        key = f"{stream}:{decode}"
        if key not in self._cache:
            records = []
            for number, t, v in self._lines(stream):
                try:
                    records.append(Record(t, from_json(v) if decode else v, number))
                except RecursionError:  # nested deeper than the decoder can follow
                    self.malformed(stream, number)
            self._cache[key] = records
        if valid is None:
            return self._cache[key]
        kept = []
        for r in self._cache[key]:
            if valid(r.value):
                kept.append(r)
            else:
                self.malformed(stream, r.line)
        return kept

    def events(self) -> list[Event]:
        return [r.value for r in self.read("events", valid=_event)]

    def frame_entries(self) -> list[FrameEntry]:
        """Frames by index: written ones whose image file exists, and dropped ones."""
        truth = self.truth_by_frame()
        entries: dict[int, FrameEntry] = {}
        inside = self.path.resolve()
        for number, t_s, v in self._lines("frames"):
            if (not isinstance(v, dict) or not _whole(v.get("index"))
                    or not isinstance(v.get("file"), (str, type(None)))):
                self.malformed("frames", number)
                continue
            index = v["index"]
            path = None
            if v.get("file"):
                path = self.path / v["file"]
                try:
                    resolved = path.resolve()
                except (OSError, ValueError):  # a NUL byte, a symlink loop
                    self.malformed("frames", number)
                    continue
                if not resolved.is_relative_to(inside):  # absolute, ../, a symlink out
                    self._outside[number] = v["file"]
                    continue
                if not path.is_file():
                    self._missing[number] = v["file"]
                    continue
            entries[index] = FrameEntry(index, t_s, path, v.get("dropped"), truth.get(index, {}))
        return [entries[i] for i in sorted(entries)]

    def frames(self) -> Iterator[Frame]:
        """The recorded frames in order, as the flight saw them (dropped ones left out),
        each with the simulator's truth when there is some."""
        import cv2

        for entry in self.frame_entries():
            if entry.path is None:
                continue
            image = cv2.imread(str(entry.path), cv2.IMREAD_UNCHANGED)
            if image is None:
                self._problem(f"{entry.path.relative_to(self.path)}: not a readable image; skipped")
                continue
            yield Frame(image, entry.t_s, entry.index, truth=entry.truth)

    def truth_by_frame(self) -> dict[int, dict]:
        """The simulator's truth for each frame index (numbers as arrays, see docs/logs.md)."""
        out = {}
        for r in self.read("truth", decode=False,
                           valid=lambda v: isinstance(v, dict) and _whole(v.get("frame"))):
            v = r.value
            out[v["frame"]] = {k: _arrays(x) for k, x in v.items() if k != "frame"}
        return out

    def pad(self):
        from vlcli.pad.file import load_pad_file

        return load_pad_file(self._required("pad.yaml"))

    def camera(self):
        from vlcli.camera.file import load_camera

        return load_camera(self._required("camera.yaml"))

    # --- internals ------------------------------------------------------------------------

    def _required(self, name: str) -> Path:
        path = self.path / name
        if not path.is_file():
            raise InputError(f"the log has no {name}", source=str(self.path))
        return path

    def _json(self, name: str) -> dict | None:
        path = self.path / name
        if not path.is_file():
            return None
        try:
            value = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            self._problem(f"{name}: unreadable ({exc}); ignored")
            return None
        if not isinstance(value, dict):
            self._problem(f"{name}: not a JSON object; ignored")
            return None
        return value

    def _lines(self, stream: str) -> Iterator[tuple[int, float, Any]]:
        """(line number, t_s, value) of each whole line."""
        path = self.path / f"{stream}.jsonl"
        if not path.is_file():
            return
        try:
            data = path.read_bytes()
        except OSError as exc:
            self._problem(f"{path.name}: cannot read: {exc.strerror}; skipped")
            return
        lines = data.split(b"\n")
        last = len(lines) - 1  # after the final newline: b"" when the file ends whole
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue
            try:
                obj = json.loads(raw)
                t_s = float(obj["t_s"])
                value = obj["value"]
                if not math.isfinite(t_s):
                    raise ValueError("t_s is not finite")
            except (ValueError, KeyError, TypeError, RecursionError):
                if number - 1 == last:
                    self._problem(f"{path.name}: line {number} is cut short (the run stopped "
                                  "while writing it); skipped")
                else:
                    self.malformed(stream, number)
                continue
            yield number, t_s, value

    def _problem(self, message: str) -> None:
        if message not in self._problems:
            self._problems.append(message)


def open_log(path: str | Path) -> Log:
    return Log(path)


def line_list(numbers: list[int]) -> str:
    """``line 4``, ``lines 4, 9, 12``; runs of consecutive lines as ranges (``lines 4-40``)."""
    runs: list[list[int]] = []
    for n in sorted(set(numbers)):
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)
    return ("line " if len(numbers) == 1 else "lines ") + text


def _event(v: Any) -> bool:
    return (isinstance(v, Event) and isinstance(v.t_s, (int, float)) and math.isfinite(v.t_s)
            and isinstance(v.kind, str) and isinstance(v.reason, str)
            and isinstance(v.state, (str, type(None))))


def _whole(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _arrays(value: Any) -> Any:
    """Lists of numbers back to arrays, decimal-integer keys back to ints (truth dicts)."""
    if isinstance(value, dict):
        return {(int(k) if isinstance(k, str) and k.lstrip("-").isdigit() else k): _arrays(v)
                for k, v in value.items()}
    if isinstance(value, list) and value and all(_numeric(v) for v in value):
        try:
            a = np.asarray(value)
            return a if a.dtype.kind in "biuf" else np.asarray(value, dtype=float)
        except (TypeError, ValueError):  # ragged
            return [_arrays(v) for v in value]
    if isinstance(value, list):
        return [_arrays(v) for v in value]
    return value


def _numeric(v: Any) -> bool:
    if isinstance(v, list):
        return all(_numeric(x) for x in v)
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
