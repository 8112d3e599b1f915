"""What ``vl calibrate`` reads, through the one input expander, :mod:`vlcli.pipeline.inputs`.

Calibrate's rule for a bad input: refuse the run (nothing is written), naming the input; every
input that names no file is reported at once, before anything is read.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from vlcli.pipeline import inputs
from vlcli.errors import InputError, InputErrors


def expand(specs: list[str]) -> list[inputs.Input]:
    """The files ``specs`` name (files, globs, folders), in order, each once; or an error."""
    entries = inputs.expand(specs)
    bad = [e for e in entries if e.error is not None]
    if len(bad) == 1:
        raise InputError(bad[0].error, source=bad[0].name)
    if bad:
        raise InputErrors([f"{e.name}: {e.error}" for e in bad])
    return entries


@dataclass(frozen=True)
class Frames:
    """The frames of ``entries``: every image, and every ``video_step``-th frame of a video.
    Iterating gives (source, grey image, the video's name or None)."""

    entries: list[inputs.Input]
    video_step: int = 5

    def estimated_count(self) -> int:
        total = 0
        for entry in self.entries:
            if entry.video:
                count = inputs.video_frame_count(entry.path) or 0
                total += max(1, -(-count // self.video_step))
            else:
                total += 1
        return total

    def __iter__(self) -> Iterator[tuple[str, np.ndarray, str | None]]:
        for item in inputs.read(self.entries, video_step=self.video_step, grey=True):
            if item.error is not None:
                raise InputError(item.error, source=item.name)
            yield item.name, item.image, item.video
