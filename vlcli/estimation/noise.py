"""The corner-noise model: how far (pixels, per image axis) a detected corner lies from the true
one, per marker.

Two pieces of evidence are combined:

- a prior that depends on the marker's size in the image: the ``aruco`` detector's corners of
  a marker ``side_px`` pixels across lie ``prior_sigma_px(side_px) = hypot(FLOOR_PX,
  SMALL_PX3 / side_px^2)`` from the truth (per axis, RMS). Markers from ~40 px up reach a
  floor of a few hundredths of a pixel; below that the blur rounds the corners over a good
  part of each edge and the error grows fast. The constants were fitted on bench/locate.py's
  "corner error against marker size" table (noise sigma 3, blur 1 px, seed 002's camera);
- the marker's own reprojection residuals after the pose fit.

They are pooled as a scaled-inverse-chi-square update: ``sigma^2 = (PRIOR_DOF * prior^2 +
RSS) / (PRIOR_DOF + dof)``, ``dof`` being the residual degrees of freedom the marker's corners
carry. A marker that fits badly (blur, a corner hit by a glint) thus gets a larger variance than
its size alone would give it; a marker that fits well cannot claim much better than the prior.

The detector is not the only source of error (issue 17): :class:`NoiseModel` adds the camera
model's own error (from the camera file) and the pad's as-built tolerance (from the pad file,
in pixels at the marker's depth), most of both as an offset a marker's corners share
(:func:`whiten`). The validity gate allows for all of it, and ``joint``'s covariance carries it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vlcli.camera.uncertainty import grid_of as projection_grid, local_camera_px

FLOOR_PX = 0.07
SMALL_PX3 = 100.0
PRIOR_DOF = 8.0


def side_px(corners_px) -> float:
    """A polygon's size in the image: the square root of its area (shoelace). A polygon that
    is not convex (a quadrilateral crossing itself, a corner pulled in: no square's image, the
    detector's blunder) is as large as its mean edge instead: its shoelace area, the
    difference of its lobes, would make it look tiny and its allowance huge."""
    pts = corners_px.tolist() if hasattr(corners_px, "tolist") else list(corners_px)
    area, perimeter = 0.0, 0.0
    turns = set()
    x0, y0 = pts[-1]
    ex, ey = x0 - pts[-2][0], y0 - pts[-2][1]
    for x1, y1 in pts:
        area += x0 * y1 - y0 * x1
        dx, dy = x1 - x0, y1 - y0
        perimeter += math.hypot(dx, dy)
        turns.add(ex * dy - ey * dx > 0)
        x0, y0, ex, ey = x1, y1, dx, dy
    if len(turns) > 1:
        return perimeter / len(pts)
    return math.sqrt(0.5 * abs(area))


def prior_sigma_px(side: float) -> float:
    """The size prior."""
    side = max(float(side), 1.0)
    return math.hypot(FLOOR_PX, SMALL_PX3 / side**2)


# The detector's own measure of its corners' scatter (``Detection.corner_sigma_px``: vl's from
# its edge fits' residuals) times this is the corner noise it implies: the edge points' scatter
# says how noisy the image is over the marker's edges, but the corners err some 2x more than
# the line fits alone predict (the blur rounding them, the inner cells beside the edges):
# measured on the locate bench's imperfect world (actual / measured, median 1.9 at dusk, 2.3
# in sun; 3 puts the RMS of actual / allowed at 0.8-0.9 in both).
MEASURED_SCALE = 3.0


def detector_sigma_px(side: float, measured_px: float | None = None) -> float:
    """The detector's corner noise for a marker ``side`` px across: the size prior, or what
    the detector measured in this image (``MEASURED_SCALE`` times its ``corner_sigma_px``)
    when that is more. The prior was fitted at noise sigma 3; a dim frame, gained up (dusk:
    the read noise times 1 / light), or an edge washed out by glare is noisier, and only the
    image says so."""
    prior = prior_sigma_px(side)
    if measured_px is None or not math.isfinite(measured_px):
        return prior
    return max(prior, MEASURED_SCALE * float(measured_px))


def corner_sigma_px(side: float, rss_px2: float, dof: float, model_px: float = 0.0) -> float:
    """The corner noise std for a marker ``side`` px across whose corners left ``rss_px2``
    (sum of squared residuals, px^2) over ``dof`` residual degrees of freedom; ``model_px``
    (the camera model's and the pad's parts of :class:`NoiseModel`) joins the size prior."""
    prior = math.hypot(prior_sigma_px(side), model_px)
    return math.sqrt((PRIOR_DOF * prior**2 + max(rss_px2, 0.0)) / (PRIOR_DOF + max(dof, 0.0)))


# --- the whole allowance: detector, camera model, pad as built --------------------------------

# The camera model's own error when the camera file does not state its projection uncertainty
# (OpenCV's sample files, vl calibrate before issue 20): px per image axis. A calibration leaves
# some tenths of a pixel: 0.25-0.6 px per axis on OpenCV's own ChArUco photos.
DEFAULT_PROJECTION_PX = 0.3
# Without a camera file (the homography path ignores lens distortion): this fraction of the
# image diagonal, px per axis.
UNCALIBRATED_MODEL_FRACTION = 0.001
# The camera file's field (under ``vl:``, or ``vl_projection_sigma_px`` in OpenCV files) that
# states the projection uncertainty: px per image axis, the standard deviation of where the
# calibrated model puts a point owing to the calibration's own parameter uncertainty, RMS over
# the image (issue 20's vl calibrate writes it).
PROJECTION_FIELD = "projection_sigma_px"
# Calibration RMS reprojection errors (px, over both axes of each point, as OpenCV reports
# them): vl calibrate's, then OpenCV's calibration samples'.
RMS_FIELDS = ("rms_px", "avg_reprojection_error")
# A pad that states no ``tolerance_mm``: one printed sheet's accuracy (docs/pads.md).
DEFAULT_TOLERANCE_MM = 0.3
# The share of the camera model's and the pad's variance that a marker's corners have in
# common (a displaced marker, or a lens error over a patch of the image, moves all its corners
# alike; the rest, e.g. a marker cut by a joint, the lens error changing across a large
# marker, is independent per corner).
SHARED_FRACTION = 0.75
# A rolling shutter (the camera file's ``rolling_shutter_ms``, vlcli/estimation/
# rolling_shutter.py): the camera's motion that may be left in the corners, per axis (1 sigma).
# Motion known (vl land: the autopilot's velocity, good to ~0.1 m/s, and its gyros' rates,
# the corners undone by them): what that leaves. Unknown (a single photo): a hovering vehicle
# or a hand-held camera, the whole skew allowed for rather than refused.
KNOWN_SPEED_MPS, KNOWN_RATE_RADPS = 0.1, 0.02
UNKNOWN_SPEED_MPS, UNKNOWN_RATE_RADPS = 0.5, 0.1


@dataclass(frozen=True)
class CameraError:
    """The camera model's own error, px per image axis, and where the figure comes from."""

    px: float
    source: str  # e.g. "camera.yaml rms_px 0.52"


def camera_error(camera, image_size_px=None) -> CameraError:
    """The camera model's error from what its file states: the calibration RMS (per axis: the
    RMS over both axes / sqrt 2) and the projection uncertainty (``DEFAULT_PROJECTION_PX``
    when not stated), added in quadrature. ``camera`` None: a fraction of the diagonal."""
    if camera is None:
        if image_size_px is None:
            return CameraError(DEFAULT_PROJECTION_PX, "no camera file, no image size")
        px = UNCALIBRATED_MODEL_FRACTION * math.hypot(*image_size_px)
        return CameraError(px, "no camera file: lens distortion ignored, "
                               f"{100 * UNCALIBRATED_MODEL_FRACTION:g} % of the image diagonal")
    meta = getattr(camera, "metadata", None) or {}
    name = getattr(camera, "name", "camera")
    parts, variance = [], 0.0
    for key in RMS_FIELDS:
        rms = _number(meta.get(key))
        if rms is not None:
            variance += rms**2 / 2
            parts.append(f"{key} {rms:.3g}")
            break
    projection = _number(meta.get(PROJECTION_FIELD))
    if projection is not None:
        parts.append(f"{PROJECTION_FIELD} {projection:.3g}")
    elif parts:
        projection = DEFAULT_PROJECTION_PX
        parts.append(f"default projection {DEFAULT_PROJECTION_PX:g}")
    else:
        projection = DEFAULT_PROJECTION_PX
        return CameraError(projection, f"{name} states no error: default {projection:g}")
    variance += projection**2
    return CameraError(math.sqrt(variance), f"{name} {' and '.join(parts)}")


def _number(value) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) and value >= 0 else None


@dataclass(frozen=True)
class Allowance:
    """How far (px per image axis) one detection's corners may lie from where a good pose puts
    them, by cause; the parts add in quadrature."""

    detector_px: float  # the detector's corner noise (size prior, or as measured in the image)
    camera_px: float  # the camera model's own error
    pad_px: float  # the pad's as-built tolerance at the marker's depth
    tolerance_mm: float  # that tolerance on the pad
    px_per_mm: float  # the marker's scale in the image (~ f / z)
    # a rolling shutter's skew left in the corners: the offset the marker's corners share and
    # their spread about it (0 with a global shutter)
    shutter_shared_px: float = 0.0
    shutter_px: float = 0.0

    @property
    def total_px(self) -> float:
        return math.sqrt(self.detector_px**2 + self.camera_px**2 + self.pad_px**2
                         + self.shutter_px2)

    @property
    def shutter_px2(self) -> float:
        return self.shutter_px**2 + self.shutter_shared_px**2

    @property
    def model_px2(self) -> float:
        return self.camera_px**2 + self.pad_px**2

    @property
    def independent_px2(self) -> float:
        """Each corner's own variance, px^2 per axis."""
        return self.detector_px**2 + (1 - SHARED_FRACTION) * self.model_px2 \
            + self.shutter_px**2

    @property
    def shared_px2(self) -> float:
        """The variance of the offset all of a marker's corners share, px^2 per axis."""
        return SHARED_FRACTION * self.model_px2 + self.shutter_shared_px**2


def shutter_px(corners_px, size_m: float, camera, readout: float,
               motion_known: bool) -> tuple[float, float]:
    """A rolling shutter's part of one marker's allowance, px per axis: the offset its
    corners share and their spread about it. A corner read ``dt`` from the frame's time moves
    ``u dt``, ``u = f (speed / depth + rate) (1 + r / f)`` px/s per axis for a speed and rate
    (``KNOWN_*`` or ``UNKNOWN_*``), ``r`` the corner's distance from the principal point and
    the depth the marker's (its size over its size in the image)."""
    if readout <= 0 or camera is None or not camera.height_px or not size_m:
        return 0.0, 0.0
    from vlcli.estimation.rolling_shutter import row_time_s

    pts = np.asarray(corners_px, float).reshape(-1, 2)
    side = side_px(pts[:4])
    f = float(camera.fx)
    depth = f * float(size_m) / max(side, 1.0)
    speed, rate = (KNOWN_SPEED_MPS, KNOWN_RATE_RADPS) if motion_known \
        else (UNKNOWN_SPEED_MPS, UNKNOWN_RATE_RADPS)
    reach = float(np.hypot(pts[:, 0] - camera.cx, pts[:, 1] - camera.cy).max()) / f
    u = f * (speed / depth + rate) * (1 + reach)
    dt = row_time_s(pts[:, 1], camera.height_px, readout)
    mean = float(dt.mean())
    return u * abs(mean), u * float(np.sqrt(np.mean((dt - mean) ** 2)))


def whiten(m, a_px2: float, b_px2: float):
    """``S^-1/2 m`` for one marker's residuals or Jacobian ``m`` (2n,) or (2n, k), rows x0, y0,
    x1, y1, ..., where ``S = a I + b (1 1' (x) I2)``: independent variance ``a`` per corner and
    per axis plus an offset of variance ``b`` shared by the ``n`` corners. The common offset
    (the corners' mean) is weighed with ``a + n b``, the rest with ``a``; ``|whiten(r)|^2`` is
    the marker's chi-square, ``whiten(J)' whiten(J)`` its information."""
    m = np.asarray(m, dtype=float)
    n = m.shape[0] // 2
    shaped = m.reshape((n, 2) + m.shape[1:])
    mean = shaped.mean(axis=0, keepdims=True)
    out = (shaped - mean) / math.sqrt(a_px2) + mean / math.sqrt(a_px2 + n * b_px2)
    return out.reshape(m.shape)


def chi2_of(residuals_px, a_px2: float, b_px2: float) -> float:
    """One marker's ``r' S^-1 r`` for its corner offsets (n, 2) (see :func:`whiten`), in plain
    Python (it runs on every frame)."""
    pts = residuals_px.tolist() if hasattr(residuals_px, "tolist") else list(residuals_px)
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    spread = sum((p[0] - mx) ** 2 + (p[1] - my) ** 2 for p in pts)
    return spread / a_px2 + n * (mx * mx + my * my) / (a_px2 + n * b_px2)


class NoiseModel:
    """The corner-noise allowance of every detection: ``NoiseModel(camera, pad)``, then
    ``allowance(detection, image_size_px)``. ``camera`` None: the uncalibrated path; ``pad``
    None (or a marker it does not state a tolerance for): ``DEFAULT_TOLERANCE_MM``.

    The pad's tolerance becomes pixels at the marker's depth, ``tolerance * f / z``, measured
    from the marker itself: its size in the image over its size on the pad (no pose needed)."""

    def __init__(self, camera=None, pad=None) -> None:
        from vlcli.estimation.rolling_shutter import readout_s

        self.camera, self.pad = camera, pad
        self._camera_error = {}
        self._grid = projection_grid(camera)  # issue 20: the calibration's map, if stated
        self._last = None
        self.pad_source = _pad_source(pad)
        self.readout_s = readout_s(camera) if camera is not None else 0.0
        # whether this frame's corners were undone by the camera's motion (the gate says)
        self.motion_known = False

    def camera_error(self, image_size_px=None) -> CameraError:
        key = None if self.camera is not None else image_size_px
        if key not in self._camera_error:
            self._camera_error[key] = camera_error(self.camera, image_size_px)
        return self._camera_error[key]

    def tolerance_mm(self, detection) -> float:
        pad = self.pad
        if pad is not None:
            if getattr(detection, "kind", "aruco") == "aruco":
                marker = pad.marker(detection.marker_id, detection.dictionary)
                if marker is not None and getattr(marker, "tolerance_m", None) is not None:
                    return 1000 * marker.tolerance_m
            if getattr(pad, "tolerance_m", None) is not None:
                return 1000 * pad.tolerance_m
        return DEFAULT_TOLERANCE_MM

    def allowance(self, detection, image_size_px=None) -> Allowance:
        corners = detection.corners_px
        side = side_px(corners[:4] if len(corners) > 4 else corners)
        tolerance = self.tolerance_mm(detection)
        size_mm = 1000 * float(detection.size_m) if detection.size_m else 0.0
        scale = side / size_mm if size_mm > 0 else 0.0
        camera_px = local_camera_px(self.camera, self._grid,
                                    self.camera_error(image_size_px).px, corners)
        shared, spread = shutter_px(corners, detection.size_m, self.camera, self.readout_s,
                                    self.motion_known)
        return Allowance(detector_sigma_px(side, getattr(detection, "corner_sigma_px", None)),
                         camera_px, tolerance * scale, tolerance, scale, shared, spread)

    def allowances(self, detections, image_size_px=None) -> list[Allowance]:
        """:meth:`allowance` of each detection. The last frame's are kept: the gate and the
        estimator behind it ask for the same detections."""
        dets = tuple(detections)
        last = self._last
        key = (image_size_px, self.motion_known)
        if last is not None and last[1] == key and len(last[0]) == len(dets) \
                and all(a is b for a, b in zip(last[0], dets)):
            return last[2]
        out = [self.allowance(d, image_size_px) for d in dets]
        self._last = (dets, key, out)
        return out

    def sigmas_px(self, detections, image_size_px=None) -> list[float]:
        """The total allowance of each detection, px per axis."""
        return [a.total_px for a in self.allowances(detections, image_size_px)]

    def model_px(self, detections, image_size_px=None) -> list[float]:
        """Per detection: the camera model's, the pad's and the rolling shutter's parts
        together (what a residual test cannot learn from the detector), px per axis."""
        return [math.sqrt(a.model_px2 + a.shutter_px2)
                for a in self.allowances(detections, image_size_px)]

    def describe(self, allowances: list[Allowance], image_size_px=None) -> str:
        """``allowed 1.03 px = corner noise 0.30 + camera model 0.90 (...) + pad tolerance
        0.40 (...)``: each part the RMS over ``allowances``, added in quadrature."""
        def rms(values) -> float:
            values = list(values)
            return math.sqrt(sum(v * v for v in values) / max(len(values), 1))

        total = rms(a.total_px for a in allowances)
        det = rms(a.detector_px for a in allowances)
        cam = rms(a.camera_px for a in allowances)
        pad = rms(a.pad_px for a in allowances)
        tolerances = sorted({round(a.tolerance_mm, 3) for a in allowances})
        tol = f"{tolerances[0]:g}" if len(tolerances) == 1 \
            else f"{tolerances[0]:g}-{tolerances[-1]:g}"
        shutter = ""
        if self.readout_s > 0:
            how = "undone by the camera's motion" if self.motion_known \
                else "the camera's motion unknown"
            part = rms(math.sqrt(a.shutter_px2) for a in allowances)
            shutter = (f" + rolling shutter {_px(part)} ({1000 * self.readout_s:g} ms readout, "
                       f"{how})")
        return (f"allowed {_px(total)} px = corner noise {_px(det)} + camera model {_px(cam)} "
                f"({self.camera_error(image_size_px).source}) + pad tolerance {_px(pad)} "
                f"({self.pad_source} {tol} mm){shutter}, in quadrature")

    def excess(self, rms_px: float, allowances: list[Allowance], image_size_px=None) -> str:
        """What it would take to explain residuals of ``rms_px`` (px per axis): the pad off by
        so many mm, or the camera model by so many px, the other parts as they are."""
        n = max(len(allowances), 1)
        det2 = sum(a.detector_px**2 + a.shutter_px2 for a in allowances) / n
        cam2 = sum(a.camera_px**2 for a in allowances) / n
        pad2 = sum(a.pad_px**2 for a in allowances) / n
        scale = math.sqrt(sum(a.px_per_mm**2 for a in allowances) / n)
        need = rms_px**2
        bits = []
        if need > det2 + cam2 and scale > 0:
            bits.append(f"a pad off by {_px(math.sqrt(need - det2 - cam2) / scale)} mm")
        if need > det2 + pad2:
            bits.append(f"a camera model off by {_px(math.sqrt(need - det2 - pad2))} px")
        return ("to explain them it would take " + " or ".join(bits)) if bits else ""


def _px(value: float) -> str:
    """Two significant figures, never an exponent."""
    return f"{value:.0f}" if value >= 9.95 else f"{value:.2g}"


def _pad_source(pad) -> str:
    if pad is None:
        return "no pad tolerance stated: default"
    where = Path(pad.source).name if getattr(pad, "source", None) else pad.name
    stated = getattr(pad, "tolerance_m", None) is not None or any(
        getattr(m, "tolerance_m", None) is not None for m in getattr(pad, "markers", ()))
    return f"{where} tolerance_mm" if stated else f"{where} states no tolerance_mm: default"
