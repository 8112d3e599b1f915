"""The whole calibration job as ``vl calibrate`` runs it: frames in, a calibrated camera out,
or one clear error saying what was wrong with the input."""

from __future__ import annotations

import dataclasses
import datetime
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vlcli import __version__
from vlcli.pad.board import CHARUCO, CHESSBOARD, KINDS, Board, load_board_file, make_board
from vlcli.calibration.capture import AutoCapture
from vlcli.calibration.check import CheckResult, check_views
from vlcli.calibration.quality import Quality, assess, undetermined_terms
from vlcli.calibration.robust import (
    Calibration,
    Rejected,
    RejectionRule,
    calibrate_views,
    usable_views,
)
from vlcli.calibration.crossval import CrossValidation, cross_validate
from vlcli.calibration.solve import FIXABLE, MIN_VIEWS, RATIONAL, CalibrationFailed, solve
from vlcli.calibration.uncertainty import (
    DEFAULT_AT_M,
    Summary,
    landing_grid,
    of_calibration,
    summaries,
)
from vlcli.calibration.views import BoardView, detect_view, markers_of_any_dictionary
from vlcli.calibration.warp import Warp, refine_with_warp, warp_columns
from vlcli.camera import CameraModel
from vlcli.camera.uncertainty import GRID_FIELD, MAX_SIGMA_PX, SCALAR_FIELD, format_grid
from vlcli.errors import InputError


def resolve_board(board: str, squares: str | None = None, square_size: str | None = None,
                  marker_size: str | None = None, dictionary: str | None = None) -> Board:
    """``--board charuco|chessboard`` with its sizes, or ``--board FILE`` from make-pad."""
    if board.lower() not in KINDS:
        given = [name for name, value in (("--squares", squares), ("--square-size", square_size),
                                          ("--marker-size", marker_size), ("--dict", dictionary))
                 if value is not None]
        if given:
            raise InputError(f"the board file defines the board; leave out {', '.join(given)}",
                             field=given[0])
        return load_board_file(board)
    for name, value, example in (("--squares", squares, "7x5"),
                                 ("--square-size", square_size, "30mm")):
        if value is None:
            raise InputError(f"a {board.lower()} board needs {name} (e.g. {example}), or give "
                             "--board FILE as written by vl make-pad --board", field=name)
    return make_board(board, squares, square_size, marker_size, dictionary)


@dataclass
class Detected:
    """Every view of the board found in the frames read."""

    views: list[BoardView] = field(default_factory=list)
    frames_read: int = 0
    video_frames_skipped: int = 0  # not still, or not in a new place
    video_frames_skipped_with_board: int = 0  # of those, the ones the board was found in
    images: dict[str, np.ndarray] = field(default_factory=dict)  # report samples: first views
    first_image: np.ndarray | None = None

    @property
    def image_size(self) -> tuple[int, int] | None:
        return self.views[0].image_size if self.views else None


def detect_frames(frames: Iterable[tuple[str, np.ndarray, str | None]], board: Board,
                  keep_images: int = 20) -> Detected:
    """Find the board in each frame; all frames must have one size. Frames of a video are
    kept only when the board is still and somewhere new (see :class:`AutoCapture`)."""
    out = Detected()
    first_source = None
    selectors: dict[str, AutoCapture] = {}
    for source, image, video in frames:
        size = (image.shape[1], image.shape[0])
        if out.first_image is None:
            out.first_image, first_source = image, source
        elif size != (out.first_image.shape[1], out.first_image.shape[0]):
            w0, h0 = out.first_image.shape[1], out.first_image.shape[0]
            raise InputError(f"the image is {size[0]}x{size[1]} but {first_source} is "
                             f"{w0}x{h0}: all views must come from one camera at one "
                             "resolution", source=source)
        out.frames_read += 1
        view = detect_view(image, board, source)
        if video is not None:
            selector = selectors.setdefault(video, AutoCapture(board, size))
            if not selector.offer(view):
                out.video_frames_skipped += 1
                out.video_frames_skipped_with_board += view.count > 0
                continue
        out.views.append(view)
        if view.count and len(out.images) < keep_images:
            out.images[source] = image
    return out


@dataclass
class Outcome:
    camera: CameraModel  # with its metadata
    board: Board
    model: str
    calibration: Calibration
    quality: Quality
    unusable: list[Rejected]
    detected: Detected
    uncertainty: list[Summary] = field(default_factory=list)  # per distance, infinity last
    crossval: CrossValidation | None = None  # None: too few views to halve
    warp: Warp | None = None  # with --board-warp


def calibrate_detected(detected: Detected, board: Board, model: str, *,
                       keep_outliers: bool = False, name: str = "camera",
                       uncertainty_at_m: tuple[float, ...] = DEFAULT_AT_M,
                       board_warp: bool = False) -> Outcome:
    require_board(detected, board)
    usable, unusable = usable_views(detected.views)
    needed = MIN_VIEWS[model]
    if len(usable) < needed:
        reasons = _summary(unusable)
        if detected.video_frames_skipped:
            reasons += (f"; {detected.video_frames_skipped} video frames passed over, the "
                        "board moving or where it had been seen")
        noun = "view" if len(usable) == 1 else "views"
        raise InputError(f"only {len(usable)} usable {noun} of {len(detected.views)} "
                         f"({reasons}); a {model} calibration needs at least {needed}, "
                         "and 10-20 give a good one")
    rule = None if keep_outliers else RejectionRule()
    try:
        calibration = calibrate_views(usable, model, rule=rule)
        calibration, held = _hold_undetermined(calibration, usable, model, rule)
    except CalibrationFailed as exc:
        raise InputError(f"the views do not determine a {model} camera ({exc}): show the "
                         "board tilted, at several places and distances") from None
    warp = None
    if board_warp:
        refined, warp = refine_with_warp(calibration.solution, calibration.views)
        calibration = dataclasses.replace(calibration, solution=refined)
    bundle = of_calibration(calibration, *(
        () if warp is None else warp_columns(calibration.solution, calibration.views, warp)))
    at = summaries(bundle, uncertainty_at_m)
    crossval = cross_validate(calibration.views, model, lambda views, m: _solve_views(
        views, m, calibration.solution.fixed))
    quality = assess(calibration, at, crossval)
    if held:
        quality = dataclasses.replace(quality, advice=(held, *quality.advice))
    solved = calibration.solution.camera
    meta = metadata(board, model, calibration, quality, len(detected.views))
    meta.update(uncertainty_metadata(bundle, uncertainty_at_m))
    if warp is not None:
        meta.update({"board_warp_mm": round(warp.centre_mm, 4),
                     "board_warp_x_mm": round(1000 * warp.w_m[0], 4),
                     "board_warp_y_mm": round(1000 * warp.w_m[1], 4)})
    camera = CameraModel(solved.width_px, solved.height_px, solved.fx, solved.fy, solved.cx,
                         solved.cy, solved.distortion, solved.model, name, meta)
    return Outcome(camera, board, model, calibration, quality, unusable, detected, at, crossval,
                   warp)


# The order in which a rational model's terms are held at 0 while the views do not determine
# it: the denominator first (its trade-off with the numerator is what runs wild), then k3, k2.
HOLD_ORDER = (("k4", "k5", "k6"), ("k3",), ("k2",))


def _hold_undetermined(calibration: Calibration, usable: list[BoardView], model: str, rule):
    """A rational model the views do not determine, solved again with its higher terms held
    at 0 (in HOLD_ORDER, as few as it takes) so it cannot run wild, and a line saying what was
    held; the calibration as it is otherwise."""
    if model != RATIONAL:
        return calibration, ""
    first = calibration.solution
    names = [n for n in first.std if n not in ("fx", "fy", "cx", "cy")]
    first_values = dict(zip(names, first.camera.distortion))
    held: tuple[str, ...] = ()
    for group in HOLD_ORDER:
        solution = calibration.solution
        values = dict(zip(names, solution.camera.distortion))
        if not [n for n in undetermined_terms(values, solution.std) if n in FIXABLE]:
            break
        held += group
        calibration = calibrate_views(usable, model, rule=rule, fixed=held)
    if not held:
        return calibration, ""
    loose = [n for n in undetermined_terms(first_values, first.std)]
    shown = ", ".join(f"{n} = {first_values[n]:.3g} ± {first.std[n]:.2g}" for n in loose)
    return calibration, (f"not determined by these views: {shown}; {', '.join(held)} held at "
                         "0 and the rest solved again")


def _solve_views(views: list[BoardView], model: str, fixed: tuple[str, ...] = ()):
    return solve([v.points_board_m for v in views], [v.corners_px for v in views],
                 views[0].image_size, model, fixed)


def uncertainty_metadata(bundle, at_m: tuple[float, ...]) -> dict:
    """The camera file's record of the projection uncertainty: the map the noise model
    reads (vlcli.camera.uncertainty) and its RMS, the scalar older readers take."""
    grid = np.nan_to_num(landing_grid(bundle, at_m), nan=MAX_SIGMA_PX, posinf=MAX_SIGMA_PX)
    rms = min(float(np.sqrt(np.mean(np.minimum(grid, MAX_SIGMA_PX) ** 2))), MAX_SIGMA_PX)
    return {SCALAR_FIELD: float(f"{rms:.4g}"), GRID_FIELD: format_grid(grid),
            "projection_sigma_at_m": " ".join(f"{d:g}" for d in at_m) + " inf",
            "observation_sigma_px": float(f"{bundle.sigma_px:.4g}")}


def _summary(rejected: list[Rejected]) -> str:
    counts = Counter(r.kind for r in rejected)
    return ", ".join(f"{n} with {kind}" for kind, n in counts.items()) or "none unusable"


def require_board(detected: Detected, board: Board) -> None:
    """Refuse frames none of which gives a view of the board, saying why."""
    if detected.frames_read == 0:
        raise InputError("no images were read")
    if any(v.count for v in detected.views):
        return
    if detected.video_frames_skipped_with_board:
        raise InputError(f"the board was found in {detected.video_frames_skipped_with_board} "
                         f"of the {detected.frames_read} frames but never held still: hold it "
                         "still for a moment in each place (or give still images)")
    raise no_board_error(detected, board)


def no_board_error(detected: Detected, board: Board) -> InputError:
    """Why no board was found, with the likeliest mistake in the board definition."""
    n = detected.frames_read
    hints = []
    sx, sy = board.squares_x, board.squares_y
    if board.kind == CHARUCO:
        foreign = sorted({i for v in detected.views for i in v.foreign_ids})
        with_markers = sum(1 for v in detected.views if v.markers)
        if foreign:
            hints.append(f"markers with ids up to {foreign[-1]} were seen, which a {sx}x{sy} "
                         "board does not have: check --squares (across x down)")
        elif with_markers:
            hints.append(f"the board's markers were found in {with_markers} of them but their "
                         f"layout is not a {sx}x{sy} board: check --squares (across x down; "
                         f"{sy}x{sx}?), --marker-size, or whether the board was printed by "
                         "OpenCV older than 4.6")
    if detected.first_image is not None and not hints:
        others = markers_of_any_dictionary(detected.first_image, board)
        if others and board.kind == CHESSBOARD:
            hints.append(f"the images show {others[0].removeprefix('DICT_')} markers: is it a "
                         "ChArUco board (--board charuco)?")
        elif others:
            hints.append(f"the images show {others[0].removeprefix('DICT_')} markers, not "
                         f"{board.dictionary.removeprefix('DICT_')}: check --dict")
    if board.kind == CHESSBOARD and not hints:
        cx, cy = board.inner_corners
        hints.append(f"--squares counts squares, {cx}x{cy} inner corners here; the whole "
                     "chessboard must be in view")
    text = f"no {board.describe()} found in any of the {n} images"
    return InputError(text + (": " + "; ".join(hints) if hints else ""), field="--board")


def metadata(board: Board, model: str, calibration: Calibration, quality: Quality,
             images: int) -> dict:
    """What the camera file records besides the camera (flat, so both formats keep it)."""
    solution = calibration.solution
    out = {"calibrated_by": f"vl {__version__}",
           "calibrated_utc": datetime.datetime.now(datetime.timezone.utc)
           .replace(microsecond=0).isoformat(),
           "board": board.describe(), "board_kind": board.kind,
           "board_squares": f"{board.squares_x}x{board.squares_y}",
           "board_square_mm": round(board.square_m * 1000, 6)}
    if board.kind == CHARUCO:
        out["board_marker_mm"] = round(board.marker_m * 1000, 6)
        out["board_dictionary"] = board.dictionary
    out.update({"model": model, "rms_px": round(solution.rms_px, 5),
                "views": len(calibration.views), "views_rejected": len(calibration.rejected),
                "corners_dropped": len(calibration.dropped),
                "images": images, "verdict": quality.verdict})
    if solution.fixed:
        out["distortion_held_at_0"] = " ".join(solution.fixed)
    for name, value in solution.std.items():
        out[f"std_{name}" + ("_px" if name in ("fx", "fy", "cx", "cy") else "")] = float(
            f"{value:.6g}")
    return out


def board_from_metadata(camera: CameraModel, source: str) -> Board:
    """The board a camera file says it was calibrated with."""
    m = camera.metadata
    if "board_kind" not in m:
        raise InputError("the camera file does not say which board it was calibrated with: "
                         "give --board", source=source)
    marker = m.get("board_marker_mm")
    return make_board(str(m["board_kind"]), str(m.get("board_squares")),
                      f"{m.get('board_square_mm')}mm",
                      None if marker is None else f"{marker}mm", m.get("board_dictionary"))


def check_board(camera: CameraModel, source: str, board: str | None = None,
                squares: str | None = None, square_size: str | None = None,
                marker_size: str | None = None, dictionary: str | None = None) -> Board:
    """``vl calibrate check``'s board: the one the options describe (a marker size or a
    dictionary without ``--board`` means ChArUco, other sizes a chessboard), else the one the
    camera file records."""
    if board is None and any(v is not None for v in (squares, square_size, marker_size,
                                                     dictionary)):
        board = CHARUCO if marker_size is not None or dictionary is not None else CHESSBOARD
    if board is None:
        return board_from_metadata(camera, source)
    return resolve_board(board, squares, square_size, marker_size, dictionary)


def check_detected(camera: CameraModel, detected: Detected, board: Board,
                   source: str = "camera") -> CheckResult:
    """How well ``camera`` fits the views found, or why no board was found in them."""
    require_board(detected, board)
    return check_views(camera, detected.views, source)


MAX_AT_M = 1e6


def detected_from_corners(path: Path, board: Board, image_size: str | None) -> Detected:
    """The views of an mrcal corners file (``--corners``), the image size given as WxH."""
    from vlcli.calibration.mrcal_io import read_corners

    if image_size is None:
        raise InputError("--corners needs --image-size WxH (e.g. 1280x720): a corners file "
                         "does not say how big the images were", field="--image-size")
    try:
        w, h = (int(n) for n in image_size.lower().split("x"))
    except ValueError:
        w = h = 0
    if not (0 < w <= 100_000 and 0 < h <= 100_000):
        raise InputError(f"{image_size!r} is not an image size: give WxH, e.g. 1280x720",
                         field="--image-size")
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not a text file"
        raise InputError(f"cannot read: {(reason or str(exc)).lower()}", source=str(path)) from None
    views = read_corners(text, board, (w, h), str(path))
    outside = [v.source for v in views if v.count and (
        v.corners_px.min() < -0.5 or v.corners_px[:, 0].max() > w - 0.5
        or v.corners_px[:, 1].max() > h - 0.5)]
    if outside:
        raise InputError(f"{outside[0]} has corners outside a {w}x{h} image: check "
                         "--image-size", source=str(path), field="--image-size")
    out = Detected(views=views, frames_read=len(views))
    return out


def uncertainty_distances(given: list[float] | None) -> tuple[float, ...]:
    """``--uncertainty-at-m`` checked: positive finite metres (infinity is always added)."""
    if not given:
        return DEFAULT_AT_M
    for value in given:
        if not (0 < value <= MAX_AT_M):  # NaN fails too
            raise InputError(f"{value:g} is not a distance: give metres above 0 (infinity is "
                             "always reported)", field="--uncertainty-at-m")
    return tuple(dict.fromkeys(float(v) for v in given))


def default_name(output: Path) -> str:
    return output.stem or "camera"


def detected_from_live(kept: list[tuple[str, np.ndarray, BoardView]]) -> Detected:
    """The views a live capture kept, as :func:`detect_frames` would give them."""
    out = Detected(frames_read=len(kept))
    for source, image, view in kept:
        out.views.append(view)
        out.images[source] = image
        if out.first_image is None:
            out.first_image = image
    return out
