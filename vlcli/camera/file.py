"""Reading and writing camera files: ROS ``camera_info`` YAML and OpenCV FileStorage YAML/XML.

``load_camera`` also accepts the name of a preset shipped with vl (``seed-002``,
``generic-720p``).
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

from vlcli.atomic import atomic_write
from vlcli.camera import FISHEYE, PINHOLE, ROS_MODELS, CameraModel
from vlcli.camera.uncertainty import GRID_FIELD, MAX_SIGMA_PX, parse_grid
from vlcli.errors import InputError


MAX_SIZE_PX = 100_000  # image width or height
MAX_FOCAL_PX = 1e6
MAX_SKEW = 1e-3  # |K[0][1]| / fx: vl's camera model has no skew, so more is refused, not ignored


def presets() -> list[str]:
    return sorted(p.name.removesuffix(".yaml") for p in resources.files("vlcli.camera.presets").iterdir()
                  if p.name.endswith(".yaml"))


def load_camera(spec: str | Path) -> CameraModel:
    """A camera from a file path (ROS or OpenCV format, told apart by content) or a preset name."""
    path = Path(spec)
    if not path.exists() and str(spec) in presets():
        with resources.as_file(resources.files("vlcli.camera.presets") / f"{spec}.yaml") as preset:
            return _load_ros(preset, preset.read_text(encoding="utf-8"))
    if not path.exists():
        raise InputError(f"no such file, and not a camera preset (presets: {', '.join(presets())})",
                         source=str(spec))
    if path.is_dir():
        raise InputError("is a folder, not a camera file", source=str(path))
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read: {(exc.strerror or str(exc)).lower()}",
                         source=str(path)) from None
    try:
        if b"\0" in data:
            raise UnicodeDecodeError("utf-8", data, 0, 1, "NUL byte")
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not a camera file (binary content): give a ROS camera_info YAML or "
                         "an OpenCV YAML/XML file", source=str(path)) from None
    if text.lstrip().startswith("%YAML") or path.suffix.lower() == ".xml" or "opencv-matrix" in text:
        return _load_opencv(path)
    return _load_ros(path, text)


def _matrix(data: dict, key: str, source: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    if key not in data:
        raise InputError("missing", source=source, field=key)
    value = data[key]
    values = value.get("data") if isinstance(value, dict) else value
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(f"{values!r} is not a list of numbers", source=source, field=key) from None
    if not np.all(np.isfinite(arr)):
        shown = ", ".join(f"{v:g}" for v in arr)
        raise InputError(f"[{shown}] has a value that is not a finite number", source=source,
                         field=key)
    if isinstance(value, dict) and ("rows" in value or "cols" in value):
        rows, cols = value.get("rows"), value.get("cols")
        if not all(isinstance(n, int) and not isinstance(n, bool) for n in (rows, cols)) \
                or rows * cols != arr.size:
            raise InputError(f"rows x cols ({rows!r} x {cols!r}) does not match the {arr.size} "
                             "numbers of data", source=source, field=key)
    if shape is not None:
        if arr.size != int(np.prod(shape)):
            raise InputError(f"needs {int(np.prod(shape))} numbers, got {arr.size}", source=source,
                             field=key)
        arr = arr.reshape(shape)
    return arr


def _size(data: dict, key: str, source: str) -> int | None:
    """The image width or height, or None when the file does not give it."""
    value = data.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not 0 < value <= MAX_SIZE_PX or int(value) != value:
        raise InputError(f"{value!r} is not a whole number of pixels from 1 to {MAX_SIZE_PX}",
                         source=source, field=key)
    return int(value)


def _check_intrinsics(K: np.ndarray, source: str, width: int | None, height: int | None) -> None:
    """A pinhole camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] that vl can use as it is."""
    def refuse(message: str) -> None:
        raise InputError(message, source=source, field="camera_matrix")

    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if list(K[2]) != [0.0, 0.0, 1.0]:
        refuse(f"the last row must be [0, 0, 1], got [{', '.join(f'{v:g}' for v in K[2])}]")
    if K[1, 0] != 0.0:
        refuse(f"K[1][0] must be 0, got {K[1, 0]:g}")
    if not (0 < fx <= MAX_FOCAL_PX and 0 < fy <= MAX_FOCAL_PX):
        refuse(f"focal lengths must be positive and at most {MAX_FOCAL_PX:g} px, got "
               f"fx={fx:g}, fy={fy:g}")
    if abs(K[0, 1]) > MAX_SKEW * fx:
        refuse(f"skew K[0][1] = {K[0, 1]:g} px: vl's camera model has none (at most "
               f"{MAX_SKEW:g} fx = {MAX_SKEW * fx:g} px)")
    if width is not None and not (0 <= cx <= width and 0 <= cy <= height):
        refuse(f"principal point ({cx:g}, {cy:g}) is outside the {width}x{height} image")


def _build(data: dict, source: str, model: str, K: np.ndarray, dist: np.ndarray,
           name: str) -> CameraModel:
    # OpenCV's own sample camera files give no image size: it is taken from the first image
    # or frame later (vlcli.camera.with_image_size).
    width, height = _size(data, "image_width", source), _size(data, "image_height", source)
    if (width is None) != (height is None):
        given, missing = ("image_width", "image_height") if height is None \
            else ("image_height", "image_width")
        raise InputError(f"missing (give both {given} and {missing}, or neither)",
                         source=source, field=missing)
    _check_intrinsics(K, source, width, height)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if model == FISHEYE and dist.size not in (0, 4):
        raise InputError(f"a fisheye model has 4 coefficients, got {dist.size}", source=source,
                         field="distortion_coefficients")
    if model == PINHOLE and dist.size not in (0, 4, 5, 8, 12, 14):
        raise InputError(f"{dist.size} coefficients is not an OpenCV distortion model "
                         "(4, 5, 8, 12 or 14)", source=source, field="distortion_coefficients")
    metadata = dict(data.get("vl")) if isinstance(data.get("vl"), dict) else {}
    metadata.update(_model_error(data, metadata, source))
    if GRID_FIELD in metadata:
        try:
            parse_grid(metadata[GRID_FIELD], width, height)
        except ValueError as exc:
            raise InputError(str(exc), source=source, field=f"vl.{GRID_FIELD}") from None
    metadata.update(_readout(metadata, source))
    return CameraModel(width, height, float(fx), float(fy), float(cx), float(cy),
                       tuple(float(v) for v in dist), model, name, metadata)


MAX_MODEL_ERROR_PX = MAX_SIGMA_PX  # a calibration error beyond this is not a calibration
READOUT_FIELD = "rolling_shutter_ms"  # under ``vl:``: the sensor's readout, first row to last
MAX_READOUT_MS = 500.0  # a readout slower than this is not a video camera's


def _model_error(data: dict, metadata: dict, source: str) -> dict:
    """The camera model's own error the file states (the gate's allowance reads it,
    vlcli/estimation/noise.py): vl's ``rms_px`` and ``projection_sigma_px`` (under ``vl``),
    OpenCV's ``avg_reprojection_error``; each a finite number of pixels, 0 or more."""
    out = {}
    given = [(f"vl.{key}", key, metadata[key]) for key in ("rms_px", "projection_sigma_px")
             if key in metadata]
    if data.get("avg_reprojection_error") is not None:
        given.append(("avg_reprojection_error", "avg_reprojection_error",
                      data["avg_reprojection_error"]))
    for field, key, value in given:
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or not 0 <= value <= MAX_MODEL_ERROR_PX:
            raise InputError(f"{value!r} is not a number of pixels from 0 to "
                             f"{MAX_MODEL_ERROR_PX:g}", source=source, field=field)
        out[key] = float(value)
    return out


def _readout(metadata: dict, source: str) -> dict:
    """The sensor's rolling-shutter readout, first row to last (``vl.rolling_shutter_ms``;
    vlcli/estimation/rolling_shutter.py): a finite number of milliseconds, 0 (a global
    shutter) to ``MAX_READOUT_MS``."""
    if READOUT_FIELD not in metadata:
        return {}
    value = metadata[READOUT_FIELD]
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or not 0 <= value <= MAX_READOUT_MS:
        raise InputError(f"{value!r} is not a readout time in milliseconds from 0 to "
                         f"{MAX_READOUT_MS:g}", source=source, field=f"vl.{READOUT_FIELD}")
    return {READOUT_FIELD: float(value)}


def _load_ros(path: Path, text: str) -> CameraModel:
    from vlcli.yaml_file import parse_yaml

    source = str(path)
    data = parse_yaml(text, source)
    if not isinstance(data, dict):
        raise InputError("a camera file must be a YAML mapping", source=source)
    distortion_model = str(data.get("distortion_model", "plumb_bob"))
    if distortion_model not in ROS_MODELS:
        raise InputError(f"{distortion_model!r} is not supported (one of: plumb_bob, "
                         "rational_polynomial, equidistant)", source=source, field="distortion_model")
    K = _matrix(data, "camera_matrix", source, (3, 3))
    dist = (_matrix(data, "distortion_coefficients", source)
            if "distortion_coefficients" in data else np.zeros(0))
    name = str(data.get("camera_name") or path.stem)
    return _build(data, source, ROS_MODELS[distortion_model], K, dist, name)


def _load_opencv(path: Path) -> CameraModel:
    import cv2

    source = str(path)
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # a parse error may surface as SystemError
        cause = exc if isinstance(exc, cv2.error) else (exc.__cause__ or exc.__context__ or exc)
        reason = " ".join(str(getattr(cause, "err", None) or cause).split())
        raise InputError(f"not a readable OpenCV FileStorage file ({reason})",
                         source=source) from None
    try:
        if not fs.isOpened():
            raise InputError("not a readable OpenCV FileStorage file", source=source)
        data: dict[str, Any] = {}
        for key in ("image_width", "image_height"):
            node = fs.getNode(key)
            data[key] = None if node.empty() else node.real()
        node = fs.getNode("avg_reprojection_error")  # OpenCV's calibration samples write it
        if not node.empty():
            data["avg_reprojection_error"] = node.real() if node.isReal() or node.isInt() \
                else node.string()
        for key in ("camera_matrix", "distortion_coefficients"):
            node = fs.getNode(key)
            if not node.empty():
                data[key] = _opencv_matrix(node, key, source)
        model_node = fs.getNode("distortion_model")
        model_name = model_node.string() if not model_node.empty() else "plumb_bob"
        name_node = fs.getNode("camera_name")
        name = name_node.string() if not name_node.empty() else path.stem
        # save_camera writes metadata as vl_* scalars; read them back the same way.
        data["vl"] = {key[3:]: (fs.getNode(key).string() if fs.getNode(key).isString()
                                else fs.getNode(key).real())
                      for key in fs.root().keys() if key.startswith("vl_")}
    finally:
        fs.release()
    if data.get("camera_matrix") is None:
        raise InputError("missing", source=source, field="camera_matrix")
    if model_name not in ROS_MODELS:
        raise InputError(f"{model_name!r} is not supported", source=source, field="distortion_model")
    K = _matrix(data, "camera_matrix", source, (3, 3))
    dist = (_matrix(data, "distortion_coefficients", source)
            if data.get("distortion_coefficients") is not None else np.zeros(0))
    return _build(data, source, ROS_MODELS[model_name], K, dist, name)


def _opencv_matrix(node, key: str, source: str) -> np.ndarray:
    """An ``!!opencv-matrix`` node's values, refused (naming ``key``) when it is anything else
    or its data does not fill rows x cols."""
    import cv2

    def refuse(message: str) -> None:
        raise InputError(message, source=source, field=key)

    if not node.isMap():
        got = "a plain list" if node.isSeq() else "a single value"
        refuse(f"{got}: write it as an !!opencv-matrix (rows, cols, dt, data), as "
               "cv2.FileStorage does")
    rows, cols, values = node.getNode("rows"), node.getNode("cols"), node.getNode("data")
    if not (rows.isInt() and cols.isInt() and values.isSeq()):
        refuse("an !!opencv-matrix needs whole-number rows and cols and a data list")
    r, c, n = int(rows.real()), int(cols.real()), values.size()
    if r < 1 or c < 1 or r * c != n:
        refuse(f"data has {n} numbers, rows x cols is {r} x {c} = {r * c}")
    if not all(values.at(i).isReal() or values.at(i).isInt() for i in range(n)):
        refuse("data must be numbers")
    try:
        return node.mat()
    except cv2.error as exc:
        refuse(f"not a readable matrix ({' '.join(str(exc.err).split())})")


def camera_to_ros_dict(camera: CameraModel) -> dict:
    _require_size(camera)
    K = camera.K
    P = np.hstack([K, np.zeros((3, 1))])
    dist = list(camera.distortion) or [0.0] * (4 if camera.model == FISHEYE else 5)
    out = {
        "image_width": camera.width_px,
        "image_height": camera.height_px,
        "camera_name": camera.name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in K.ravel()]},
        "distortion_model": camera.ros_distortion_model,
        "distortion_coefficients": {"rows": 1, "cols": len(dist), "data": [float(v) for v in dist]},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in P.ravel()]},
    }
    if camera.metadata:
        out["vl"] = camera.metadata
    return out


def save_camera(camera: CameraModel, path: str | Path, fmt: str = "ros") -> None:
    """Write ``camera`` as ROS camera_info YAML (``fmt="ros"``) or OpenCV YAML (``"opencv"``)."""
    atomic_write(Path(path), camera_writer(camera, fmt))


def camera_writer(camera: CameraModel, fmt: str = "ros") -> Callable[[Path], None]:
    """What writes ``camera``'s file to a path in ``fmt`` (checked now, written later: for
    :func:`save_camera` or a :class:`vlcli.atomic.Staging` of several files)."""
    _require_size(camera)
    if fmt == "ros":
        import yaml

        text = yaml.safe_dump(camera_to_ros_dict(camera), sort_keys=False)
        return lambda p: p.write_text(text, encoding="utf-8")
    elif fmt == "opencv":
        import cv2

        def write(p: Path) -> None:
            fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
            fs.write("image_width", camera.width_px)
            fs.write("image_height", camera.height_px)
            fs.write("camera_name", camera.name)
            fs.write("camera_matrix", camera.K)
            fs.write("distortion_model", camera.ros_distortion_model)
            fs.write("distortion_coefficients", camera.D.reshape(1, -1))
            for key, value in camera.metadata.items():
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    fs.write(f"vl_{key}", float(value))
                elif isinstance(value, str):
                    fs.write(f"vl_{key}", value)
            fs.release()

        return write
    else:
        raise InputError(f"unknown camera file format {fmt!r} (ros or opencv)")


def _require_size(camera: CameraModel) -> None:
    if not camera.size_known:
        raise InputError("the camera has no image size to write: give image_width and "
                         "image_height", source=camera.name)


def fov_deg(camera: CameraModel) -> tuple[float, float]:
    """Horizontal and vertical field of view of the undistorted pinhole, in degrees."""
    return (math.degrees(2 * math.atan(camera.width_px / 2 / camera.fx)),
            math.degrees(2 * math.atan(camera.height_px / 2 / camera.fy)))
