"""``--report DIR``: where corners were seen, an undistorted sample, the per-view errors."""

from __future__ import annotations

import colorsys
import contextlib
from pathlib import Path

import numpy as np

from vlcli.calibration.run import Outcome
from vlcli.camera import FISHEYE, CameraModel
from vlcli.atomic import Staging
from vlcli.errors import InputError

COVERAGE = "coverage.png"
UNDISTORTED = "undistorted.png"
VIEW_ERRORS = "view_errors.png"


def _colour(i: int, n: int) -> tuple[int, int, int]:
    r, g, b = colorsys.hsv_to_rgb(i / max(1, n), 0.85, 1.0)
    return int(b * 255), int(g * 255), int(r * 255)


def coverage_image(outcome: Outcome) -> np.ndarray:
    """Every corner used, one colour per view, over a dimmed sample; the 10x10 grid the
    coverage figure counts; rejected views' corners as red crosses."""
    import cv2

    cam = outcome.camera
    w, h = cam.width_px, cam.height_px
    base = _sample(outcome)
    canvas = cv2.cvtColor((base * 0.35).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    for k in range(1, 10):
        cv2.line(canvas, (k * w // 10, 0), (k * w // 10, h - 1), (60, 60, 60), 1)
        cv2.line(canvas, (0, k * h // 10), (w - 1, k * h // 10), (60, 60, 60), 1)
    views = outcome.calibration.views
    for i, view in enumerate(views):
        colour = _colour(i, len(views))
        hull = cv2.convexHull(view.corners_px.astype(np.float32)).astype(np.int32)
        cv2.polylines(canvas, [hull], True, colour, 1, cv2.LINE_AA)
        for x, y in view.corners_px:
            cv2.circle(canvas, (int(round(x)), int(round(y))), 2, colour, -1, cv2.LINE_AA)
    rejected = {r.source for r in outcome.calibration.rejected}
    for view in outcome.detected.views:
        if view.source in rejected:
            for x, y in view.corners_px:
                cv2.drawMarker(canvas, (int(round(x)), int(round(y))), (0, 0, 255),
                               cv2.MARKER_TILTED_CROSS, 6, 1)
    q = outcome.quality
    _text(canvas, f"{len(views)} views, {q.coverage:.0%} of the grid covered, "
                  f"verdict: {q.verdict}", (8, 20))
    return canvas


def _sample(outcome: Outcome) -> np.ndarray:
    images = outcome.detected.images
    for view in outcome.calibration.views:
        if view.source in images:
            return images[view.source].astype(np.float32)
    cam = outcome.camera
    return np.full((cam.height_px, cam.width_px), 128, np.float32)


def undistort(image: np.ndarray, camera: CameraModel) -> np.ndarray:
    """``image`` as an ideal pinhole camera with the same focal length would see it."""
    import cv2

    if camera.model == FISHEYE:
        K_new = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(
            camera.K, camera.D, camera.size, np.eye(3), balance=0.5)
        return cv2.fisheye.undistortImage(image, camera.K, camera.D, Knew=K_new)
    return cv2.undistort(image, camera.K, camera.D)


def undistorted_image(outcome: Outcome) -> np.ndarray:
    """The sample as taken (left) and undistorted (right)."""
    import cv2

    sample = _sample(outcome).astype(np.uint8)
    both = np.hstack([sample, undistort(sample, outcome.camera)])
    canvas = cv2.cvtColor(both, cv2.COLOR_GRAY2BGR)
    _text(canvas, "as taken", (8, 20))
    _text(canvas, "undistorted", (sample.shape[1] + 8, 20))
    return canvas


def view_errors_image(outcome: Outcome, width: int = 900, height: int = 360) -> np.ndarray:
    """A bar per view: used views blue, rejected outliers red; the median and the limit."""
    import cv2

    cal = outcome.calibration
    bars = [(v.source, float(e), False) for v, e in zip(cal.views, cal.solution.per_view_rms_px)]
    bars += [(r.source, float(r.rms_px), True) for r in cal.rejected if r.rms_px is not None]
    canvas = np.full((height, width, 3), 255, np.uint8)
    left, right, top, bottom = 60, 20, 30, 40
    top_px = max(max(e for _, e, _ in bars), cal.limit_px or 0.0) * 1.1 or 1.0
    plot_w, plot_h = width - left - right, height - top - bottom

    def y_of(value: float) -> int:
        return int(round(top + plot_h * (1 - value / top_px)))

    cv2.rectangle(canvas, (left, top), (left + plot_w, top + plot_h), (0, 0, 0), 1)
    for k in range(5):
        value = top_px * k / 4
        cv2.putText(canvas, f"{value:.2f}", (4, y_of(value) + 4), cv2.FONT_HERSHEY_SIMPLEX,
                    0.4, (0, 0, 0), 1, cv2.LINE_AA)
    step = plot_w / len(bars)
    for i, (_source, value, rejected) in enumerate(bars):
        x0 = int(left + i * step + step * 0.15)
        x1 = int(left + (i + 1) * step - step * 0.15)
        colour = (40, 40, 220) if rejected else (200, 120, 40)
        cv2.rectangle(canvas, (x0, y_of(value)), (max(x0, x1), top + plot_h), colour, -1)
        if len(bars) <= 40:
            cv2.putText(canvas, str(i + 1), (x0, top + plot_h + 14), cv2.FONT_HERSHEY_SIMPLEX,
                        0.35, (0, 0, 0), 1, cv2.LINE_AA)
    median = float(np.median(cal.solution.per_view_rms_px))
    cv2.line(canvas, (left, y_of(median)), (left + plot_w, y_of(median)), (0, 160, 0), 1)
    if cal.limit_px is not None:
        cv2.line(canvas, (left, y_of(cal.limit_px)), (left + plot_w, y_of(cal.limit_px)),
                 (0, 140, 255), 1)
    cv2.putText(canvas, "reprojection error per view (px): blue used, red rejected; green "
                "median, orange rejection limit", (left, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(canvas, "view", (left + plot_w // 2, height - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (0, 0, 0), 1, cv2.LINE_AA)
    return canvas


def _text(canvas: np.ndarray, text: str, origin: tuple[int, int]) -> None:
    import cv2

    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                cv2.LINE_AA)


def check_report_dir(directory: str | Path) -> None:
    """Refuse a report folder that cannot be one, before anything else is written."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputError("cannot make the report folder: a file of that name exists",
                         source=str(directory))


def report_pngs(outcome: Outcome) -> dict[str, bytes]:
    """The three PNGs, encoded, by file name."""
    import cv2

    images = {COVERAGE: coverage_image(outcome), UNDISTORTED: undistorted_image(outcome),
              VIEW_ERRORS: view_errors_image(outcome)}
    return {name: cv2.imencode(".png", image)[1].tobytes() for name, image in images.items()}


def write_report(directory: str | Path, outcome: Outcome) -> list[Path]:
    """Write the three PNGs into ``directory`` (made if missing); returns their paths."""
    return save_outcome(outcome, None, report_dir=directory)


def save_outcome(outcome: Outcome, camera_path: str | Path | None, fmt: str = "ros", *,
                 report_dir: str | Path | None = None) -> list[Path]:
    """The camera file (unless ``camera_path`` is None) and the report's PNGs in
    ``report_dir`` (made if missing), all or none: each is staged beside its target first, so
    a folder that cannot be written leaves an existing camera file as it was. Returns the
    paths written, the camera file first."""
    from vlcli.camera.file import camera_writer

    files: dict[Path, object] = {}
    if camera_path is not None:
        files[Path(camera_path)] = camera_writer(outcome.camera, fmt)
    made: list[Path] = []  # folders made here, innermost first
    if report_dir is not None:
        directory = Path(report_dir)
        check_report_dir(directory)
        for name, data in report_pngs(outcome).items():
            files[directory / name] = lambda p, data=data: p.write_bytes(data)
        made = [d for d in (directory, *directory.parents) if not d.exists()]
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot make the report folder: {exc.strerror}",
                             source=str(directory)) from None
    try:
        with Staging() as stage:
            for path, fill in files.items():
                stage.write(path, fill)
            stage.commit()
    except Exception:
        for folder in made:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    return list(files)
