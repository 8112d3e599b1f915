"""The hooks a vl plugin may implement.

Every hook *registers* things: it is called once per run with a ``register`` callable and does
no per-frame work. Per-frame work calls the registered objects directly.

``register(name, factory)`` adds one thing under ``name`` (a short lower-case word users type,
e.g. ``--detector aruco``). What ``factory`` must be is said by each hook.
"""

from __future__ import annotations

from typing import Any, Callable

import pluggy

hookspec = pluggy.HookspecMarker("vl")
hookimpl = pluggy.HookimplMarker("vl")

Register = Callable[[str, Any], None]


@hookspec
def register_pads(register: Register) -> None:
    """Register built-in pad layouts.

    ``factory`` is a zero-argument callable returning a :class:`vlcli.pad.Pad`.
    The name is what ``vl make-pad NAME`` and ``--pad NAME`` accept.
    """


@hookspec
def register_detectors(register: Register) -> None:
    """Register marker detectors.

    ``factory(pad, camera)`` returns an object with ``detect(image) -> list[Detection]``; ``pad``
    is a :class:`vlcli.pad.Pad`, ``camera`` a :class:`vlcli.camera.CameraModel` or ``None``.
    A detector whose ``detect`` also takes a ``hint`` keyword (a
    :class:`vlcli.types.DetectionHint`: the regions the frames before predict) is tracked on
    image sequences (``vl land``, ``vl replay``); it must then search only there, and is
    called without a hint whenever the whole image is to be searched.
    """


@hookspec
def register_estimators(register: Register) -> None:
    """Register pose estimators.

    ``factory(pad, camera)`` returns an object with
    ``estimate(detections, attitude=None, image_size_px=None) -> PoseEstimate | None``,
    always called with these keywords:

    - ``detections``: a list of :class:`vlcli.types.Detection` (possibly a subset of what the
      detector found: the validity gate may have dropped markers that disagree);
    - ``attitude``: ``None`` or a :class:`vlcli.estimation.attitude.Attitude` (the autopilot's
      roll and pitch, the camera mount);
    - ``image_size_px``: ``(width, height)`` of the image, always given by vl's pipeline
      (an estimator without a camera file may need it; others ignore it).

    It returns ``None`` when these markers give no pose, and may raise
    :class:`vlcli.errors.VlError` saying why (an ``InputError`` stops the run). vl never calls
    it alone: :class:`vlcli.estimation.gate.PoseGate` wraps it and refuses poses the markers
    do not agree with.
    """


@hookspec
def register_filters(register: Register) -> None:
    """Register state filters (vision + attitude + rangefinder fusion), docs/filters.md.

    ``factory(config)`` returns an object with ``predict(t_s)`` and ``update(measurement)`` and a
    ``state`` property giving the current ``TargetState``. ``config`` is a
    :class:`vlcli.filtering.FilterConfig` (a small frozen dataclass whose defaults suit a
    landing: process noise, attitude error, outlier gate probability, staleness limit,
    rangefinder takeover height 0.5 m ...), or ``None`` for the defaults; a filter reads the
    fields it understands. ``predict(t_s)`` moves the state to ``t_s`` (vehicle clock, seconds);
    ``update(measurement)`` fuses one :class:`vlcli.types.Measurement` and returns whether it was
    accepted (``False``: refused by the gate, too old, or nothing usable in it).
    """


@hookspec
def register_camera_sources(register: Register) -> None:
    """Register camera sources (device, file, simulator).

    ``factory(spec, camera, **options)`` returns an iterable of ``Frame`` objects with a
    ``close()`` method (see :class:`vlcli.camera.sources.CameraSource`); ``spec`` is the part of
    the user's ``--source`` string the resolver (:func:`vlcli.camera.sources.resolve`) hands to
    this source, e.g. ``0`` or ``video.mp4``; ``camera`` a ``CameraModel`` or None. Live
    sources stamp ``t_capture_s`` with ``time.monotonic()``; recordings with their own times.
    A source that cannot be opened raises :class:`vlcli.errors.InputError`.
    """


@hookspec
def register_controllers(register: Register) -> None:
    """Register landing controllers (``precland``, ``servo``, ...).

    ``factory(config)`` returns an object with ``step(state, telemetry) -> Command``.
    """
