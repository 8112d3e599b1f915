"""Reading a log directory that :class:`vlcli.land.recorder.Recorder` wrote (docs/logs.md),
also one cut short by a crash or a kill: what is whole is read, what is not is skipped and
listed in :attr:`Log.problems`, never raised.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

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
        self.problems: list[str] = []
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
        elif int(self.meta.get("version", 0)) > VERSION:
            raise InputError(f"log format version {self.meta.get('version')} is newer than "
                             f"this vl reads ({VERSION}); upgrade vl",
                             source=str(self.path / "meta.json"))
        self.config: dict = self._json("config.json") or {}
        self.end: dict | None = self._json("end.json")
        if self.end is None:
            self._problem("the run did not finish cleanly (no end.json): killed or crashed; "
                          "reading what was written")
        self._cache: dict[str, list[Record]] = {}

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

    def read(self, stream: str, *, decode: bool = True) -> list[Record]:
        """Every whole line of ``<stream>.jsonl`` in order; [] when the stream is absent.
        With ``decode``, dataclasses come back as themselves (:func:`vlcli.land.jsonable.from_json`)."""
        key = f"{stream}:{decode}"
        if key not in self._cache:
            self._cache[key] = [Record(t, from_json(v) if decode else v)
                                for t, v in self._lines(stream)]
        return self._cache[key]

    def events(self) -> list[Event]:
        return [r.value for r in self.read("events") if isinstance(r.value, Event)]

    def frame_entries(self) -> list[FrameEntry]:
        """Frames by index: written ones whose image file exists, and dropped ones."""
        truth = self.truth_by_frame()
        entries: dict[int, FrameEntry] = {}
        for t_s, v in self._lines("frames"):
            if not isinstance(v, dict) or not isinstance(v.get("index"), int):
                self._problem(f"frames.jsonl: an entry without an index at t_s={t_s}; skipped")
                continue
            index = v["index"]
            path = None
            if v.get("file"):
                path = self.path / v["file"]
                if not path.is_file():
                    self._problem(f"frames.jsonl: {v['file']} is listed but missing; skipped")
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
        for r in self.read("truth", decode=False):
            v = r.value
            if isinstance(v, dict) and isinstance(v.get("frame"), int):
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
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            self._problem(f"{name}: unreadable ({exc}); ignored")
            return None
        if not isinstance(value, dict):
            self._problem(f"{name}: not a JSON object; ignored")
            return None
        return value

    def _lines(self, stream: str) -> Iterator[tuple[float, Any]]:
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
            except (ValueError, KeyError, TypeError):
                if number - 1 == last:
                    self._problem(f"{path.name}: line {number} is cut short (the run stopped "
                                  "while writing it); skipped")
                else:
                    self._problem(f"{path.name}: line {number} is not a log line; skipped")
                continue
            yield t_s, value

    def _problem(self, message: str) -> None:
        if message not in self.problems:
            self.problems.append(message)


def open_log(path: str | Path) -> Log:
    return Log(path)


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
