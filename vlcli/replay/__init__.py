"""``vl replay``: a recorded flight's frames and telemetry back through the landing pipeline
(docs/replay.md).

:mod:`.recording` is what any input becomes (frames with times, telemetry, the flight's own
results and truth); :mod:`.from_log`, :mod:`.from_media` and :mod:`.telemetry_log` read the
inputs; :mod:`.align` finds the clock offset between a video and a telemetry log;
:mod:`.measure` and :mod:`.run` drive :class:`vlcli.pipeline.pipeline.Pipeline` (detection and
estimation in parallel over frames, the filter in order); :mod:`.metrics`, :mod:`.tables`,
:mod:`.plots`, :mod:`.video` and :mod:`.report` make the outputs.
"""
