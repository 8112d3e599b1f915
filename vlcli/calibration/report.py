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
UNCERTAINTY = "uncertainty.png"
DENSITY = "density.png"
CONTOURS_PX = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)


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
    for d in outcome.calibration.dropped:
        cv2.drawMarker(canvas, (int(round(d.corner_px[0])), int(round(d.corner_px[1]))),
                       (0, 140, 255), cv2.MARKER_SQUARE, 9, 1)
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


def uncertainty_image(outcome: Outcome) -> np.ndarray:
    """The projection uncertainty over the image (the worst of the distances evaluated, px,
    log colour scale) with contours at CONTOURS_PX, and the corners used as dots."""
    import cv2

    cam = outcome.camera
    w, h = cam.width_px, cam.height_px
    maps = [u.map_px for u in outcome.uncertainty]
    if not maps:
        return np.zeros((h, w, 3), np.uint8)
    xs, ys = outcome.uncertainty[0].xs, outcome.uncertainty[0].ys
    worst = np.maximum.reduce(maps).astype(np.float32)
    # the map over every pixel: its nodes span xs[0]..xs[-1], ys[0]..ys[-1]
    gx = np.clip((np.arange(w) - xs[0]) / (xs[-1] - xs[0]) * (len(xs) - 1), 0, len(xs) - 1)
    gy = np.clip((np.arange(h) - ys[0]) / (ys[-1] - ys[0]) * (len(ys) - 1), 0, len(ys) - 1)
    mx, my = np.meshgrid(gx.astype(np.float32), gy.astype(np.float32))
    full = cv2.remap(worst, mx, my, cv2.INTER_LINEAR)
    lo, hi = np.log10(0.05), np.log10(20.0)
    level = np.clip((np.log10(np.maximum(full, 1e-6)) - lo) / (hi - lo), 0, 1)
    canvas = cv2.applyColorMap((level * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
    for contour_px in CONTOURS_PX:
        mask = (full >= contour_px).astype(np.uint8)
        found, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
        if not found:
            continue
        cv2.drawContours(canvas, found, -1, (255, 255, 255), 1, cv2.LINE_AA)
        longest = max(found, key=len)
        x, y = longest[len(longest) // 2][0]
        _text(canvas, f"{contour_px:g}", (int(min(max(x, 4), w - 40)), int(min(max(y, 14), h - 4))))
    for view in outcome.calibration.views:
        for x, y in view.corners_px:
            cv2.circle(canvas, (int(round(x)), int(round(y))), 1, (40, 40, 40), -1)
    at = ", ".join("infinity" if u.at_m is None else f"{u.at_m:g} m" for u in outcome.uncertainty)
    _text(canvas, f"projection uncertainty, px (worst of {at})", (8, 20))
    return canvas


def density_image(outcome: Outcome) -> np.ndarray:
    """Corners used per cell of the image (darker: fewer; red: none), the count in each cell,
    and the edges no corner came near, named."""
    import cv2

    from vlcli.calibration.quality import EDGE_BAND

    cam = outcome.camera
    w, h = cam.width_px, cam.height_px
    q = outcome.quality
    counts = q.density
    rows, cols = counts.shape
    canvas = np.zeros((h, w, 3), np.uint8)
    top = max(int(counts.max()), 1)
    for r in range(rows):
        for c in range(cols):
            x0, x1 = c * w // cols, (c + 1) * w // cols
            y0, y1 = r * h // rows, (r + 1) * h // rows
            n = int(counts[r, c])
            level = int(60 + 195 * np.log1p(n) / np.log1p(top))
            colour = (40, 40, 160) if n == 0 else (level, level, level)
            cv2.rectangle(canvas, (x0, y0), (x1 - 1, y1 - 1), colour, -1)
            cv2.rectangle(canvas, (x0, y0), (x1 - 1, y1 - 1), (90, 90, 90), 1)
            cv2.putText(canvas, str(n), (x0 + 3, y1 - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                        (0, 0, 0) if n else (255, 255, 255), 1, cv2.LINE_AA)
    band_x, band_y = int(EDGE_BAND * w), int(EDGE_BAND * h)
    bands = {"left": (0, 0, band_x, h), "right": (w - band_x, 0, w, h),
             "top": (0, 0, w, band_y), "bottom": (0, h - band_y, w, h)}
    for edge in q.edges_missing:
        x0, y0, x1, y1 = bands[edge]
        cv2.rectangle(canvas, (x0, y0), (x1 - 1, y1 - 1), (0, 0, 255), 3)
    missing = ", ".join(q.edges_missing) or "none"
    _text(canvas, f"corners per cell; edges with no corner within {EDGE_BAND:.0%}: {missing}",
          (8, 20))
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
    """The report's PNGs, encoded, by file name."""
    import cv2

    images = {COVERAGE: coverage_image(outcome), UNDISTORTED: undistorted_image(outcome),
              VIEW_ERRORS: view_errors_image(outcome), UNCERTAINTY: uncertainty_image(outcome),
              DENSITY: density_image(outcome)}
    return {name: cv2.imencode(".png", image)[1].tobytes() for name, image in images.items()}


def write_report(directory: str | Path, outcome: Outcome) -> list[Path]:
    """Write the report's PNGs into ``directory`` (made if missing); returns their paths."""
    return save_outcome(outcome, None, report_dir=directory)


def save_outcome(outcome: Outcome, camera_path: str | Path | None, fmt: str = "ros", *,
                 report_dir: str | Path | None = None, corners_path: str | Path | None = None,
                 cameramodel_path: str | Path | None = None) -> list[Path]:
    """The camera file (unless ``camera_path`` is None), the report's PNGs in ``report_dir``
    (made if missing), the corners used as an mrcal corners file and the camera as an mrcal
    .cameramodel, all or none: each is staged beside its target first, so a folder that cannot
    be written leaves an existing camera file as it was. Returns the paths written, the camera
    file first."""
    from vlcli.calibration.mrcal_io import cameramodel_text, corners_text
    from vlcli.camera.file import camera_writer

    files: dict[Path, object] = {}
    if camera_path is not None:
        files[Path(camera_path)] = camera_writer(outcome.camera, fmt)
    if cameramodel_path is not None:
        text = cameramodel_text(outcome.camera)
        files[Path(cameramodel_path)] = lambda p, text=text: p.write_text(text)
    if corners_path is not None:
        text = corners_text(outcome.detected.views, outcome.board)
        files[Path(corners_path)] = lambda p, text=text: p.write_text(text)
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
