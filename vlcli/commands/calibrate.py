"""``vl calibrate``: a camera file from views of a board; ``vl calibrate check``: how well a
camera file fits new views."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer
from typer.core import TyperCommand, TyperGroup

_DEFAULT = "calibrate"


class _PathContext(typer.Context):
    @property
    def command_path(self) -> str:
        return super().command_path.rstrip()


class _DefaultCommand(TyperCommand):
    """The calibration itself, run when the first word is not a sub-command."""

    context_class = _PathContext


class _CalibrateGroup(TyperGroup):
    """``vl calibrate IMAGES...`` calibrates; ``vl calibrate check CAMERA IMAGES...`` checks."""

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:
        if not args:
            args = ["--help"]
        if args[0] not in self.commands or args[0] == _DEFAULT:
            args = [_DEFAULT, *args]
        return super().parse_args(ctx, args)

    def resolve_command(self, ctx: typer.Context, args: list[str]):
        name, command, rest = super().resolve_command(ctx, args)
        return ("" if name == _DEFAULT else name), command, rest


class Model(str, Enum):
    pinhole = "pinhole"
    rational = "rational"
    fisheye = "fisheye"


class Format(str, Enum):
    ros = "ros"
    opencv = "opencv"


BoardOpt = Annotated[str, typer.Option(
    "--board", help="charuco (default), chessboard, or a board file written by "
                    "'vl make-pad --board'.", rich_help_panel="Board")]
SquaresOpt = Annotated[Optional[str], typer.Option(
    "--squares", help="Squares across x down, e.g. 7x5 (not inner corners).",
    rich_help_panel="Board")]
SquareSizeOpt = Annotated[Optional[str], typer.Option(
    "--square-size", help="Printed square side, e.g. 30mm (mm, cm, m or in).",
    rich_help_panel="Board")]
MarkerSizeOpt = Annotated[Optional[str], typer.Option(
    "--marker-size", help="ChArUco marker side, e.g. 22mm.", rich_help_panel="Board")]
DictOpt = Annotated[Optional[str], typer.Option(
    "--dict", help="ChArUco marker dictionary, e.g. 6x6_250 (the default).",
    rich_help_panel="Board")]
VideoStepOpt = Annotated[int, typer.Option(
    "--video-step", min=1, help="Examine every N-th frame of a video input.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="One JSON document for scripts.")]


def calibrate(
    inputs: Annotated[Optional[list[str]], typer.Argument(
        metavar="INPUT...", help="Images, folders, globs ('frames/*.jpg') or video files.",
        show_default=False)] = None,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="The camera file to write.", show_default=False)] = None,
    board: BoardOpt = "charuco",
    squares: SquaresOpt = None,
    square_size: SquareSizeOpt = None,
    marker_size: MarkerSizeOpt = None,
    dictionary: DictOpt = None,
    model: Annotated[Model, typer.Option(
        "--model", help="pinhole: plumb-bob distortion (k1 k2 p1 p2 k3); rational: 8 "
                        "coefficients; fisheye: equidistant (k1..k4).")] = Model.pinhole,
    fmt: Annotated[Format, typer.Option(
        "--format", help="ROS camera_info YAML or OpenCV FileStorage YAML.")] = Format.ros,
    report: Annotated[Optional[Path], typer.Option(
        "--report", help="Folder for coverage.png, density.png, uncertainty.png, "
                         "undistorted.png and view_errors.png.",
        show_default=False)] = None,
    live: Annotated[Optional[str], typer.Option(
        "--live", help="Capture from a camera source: an OpenCV index (0), /dev/video0, a URL, "
                       "a video file, a GStreamer pipeline or picamera2. Views are kept "
                       "automatically when the board is still and somewhere new (works "
                       "headless); with a display, space keeps a view and q stops.",
        rich_help_panel="Live capture", show_default=False)] = None,
    views: Annotated[int, typer.Option(
        "--views", min=1, help="Live capture: stop after this many views.",
        rich_help_panel="Live capture")] = 20,
    live_seconds: Annotated[Optional[float], typer.Option(
        "--live-seconds", min=0, help="Live capture: stop after this many seconds.",
        rich_help_panel="Live capture", show_default=False)] = None,
    video_step: VideoStepOpt = 5,
    keep_outliers: Annotated[bool, typer.Option(
        "--keep-outliers", help="Use every view; do not reject views that fit badly.")] = False,
    uncertainty_at_m: Annotated[Optional[list[float]], typer.Option(
        "--uncertainty-at-m", help="Distance (m) of the world points whose projection "
                                   "uncertainty is reported; repeat for several. Infinity is "
                                   "always added. Default: the landing range, 1 and 10 m.",
        show_default=False)] = None,
    board_warp: Annotated[bool, typer.Option(
        "--board-warp", help="Solve for the board's bow out of its plane too (two parabolas, "
                             "as mrcal models it) and report it in mm.",
        rich_help_panel="Board")] = False,
    corners_out: Annotated[Optional[Path], typer.Option(
        "--export-corners", help="Also write the corners found as an mrcal corners file "
                                 "(mrcal-calibrate-cameras --corners-cache).",
        rich_help_panel="mrcal", show_default=False)] = None,
    cameramodel: Annotated[Optional[Path], typer.Option(
        "--cameramodel", help="Also write the camera as an mrcal .cameramodel.",
        rich_help_panel="mrcal", show_default=False)] = None,
    corners_in: Annotated[Optional[Path], typer.Option(
        "--corners", help="Calibrate from an mrcal corners file instead of images (with "
                          "--image-size).", rich_help_panel="mrcal", show_default=False)] = None,
    image_size: Annotated[Optional[str], typer.Option(
        "--image-size", help="With --corners: the images' size, e.g. 1280x720.",
        rich_help_panel="mrcal", show_default=False)] = None,
    as_json: JsonOpt = False,
) -> None:
    """Calibrate a camera from views of a board: vl calibrate frames/*.jpg --squares 7x5
    --square-size 30mm --marker-size 22mm -o camera.yaml

    To check an existing calibration on new views: vl calibrate check CAMERA INPUT...
    """
    from vlcli.calibration import run as core
    from vlcli.errors import InputError

    if output is None:
        raise InputError("missing: the camera file to write, e.g. -o camera.yaml", field="-o")
    sources = [name for name, given in (("INPUT", bool(inputs)), ("--live", live is not None),
                                        ("--corners", corners_in is not None)) if given]
    if len(sources) > 1:
        raise InputError(f"give one of images, --live or --corners, not {' and '.join(sources)}",
                         field=sources[1])
    if not sources:
        raise InputError("give images, a video, --live CAMERA or --corners FILE", field="INPUT")
    at_m = core.uncertainty_distances(uncertainty_at_m)
    the_board = core.resolve_board(board, squares, square_size, marker_size, dictionary)
    if live is not None:
        detected = _live(live, the_board, views, live_seconds)
    elif corners_in is not None:
        detected = core.detected_from_corners(corners_in, the_board, image_size)
    else:
        detected = _read(inputs, the_board, video_step)
    outcome = core.calibrate_detected(detected, the_board, model.value,
                                      keep_outliers=keep_outliers,
                                      name=core.default_name(output), uncertainty_at_m=at_m,
                                      board_warp=board_warp)
    from vlcli.calibration.report import save_outcome

    written = save_outcome(outcome, output, fmt.value, report_dir=report,
                           corners_path=corners_out, cameramodel_path=cameramodel)[1:]
    if as_json:
        typer.echo(json.dumps(_outcome_json(outcome, output, written), indent=2))
    else:
        _print_outcome(outcome, output, fmt.value, written)


def check(
    camera: Annotated[str, typer.Argument(
        metavar="CAMERA", help="A camera file (ROS or OpenCV YAML) or preset.",
        show_default=False)],
    inputs: Annotated[list[str], typer.Argument(
        metavar="INPUT...", help="New images, globs, folders or video files.",
        show_default=False)],
    board: Annotated[Optional[str], typer.Option(
        "--board", help="charuco, chessboard or a board file; default: the board the camera "
                        "file records.", rich_help_panel="Board", show_default=False)] = None,
    squares: SquaresOpt = None,
    square_size: SquareSizeOpt = None,
    marker_size: MarkerSizeOpt = None,
    dictionary: DictOpt = None,
    video_step: VideoStepOpt = 5,
    as_json: JsonOpt = False,
) -> None:
    """The error of an existing calibration on new views of the board."""
    from vlcli.calibration import run as core
    from vlcli.camera.file import load_camera

    cam = load_camera(camera)
    the_board = core.check_board(cam, camera, board, squares, square_size, marker_size,
                                 dictionary)
    detected = _read(inputs, the_board, video_step)
    if not cam.size_known and detected.image_size is not None:
        from vlcli.camera import with_image_size
        from vlcli.commands.console import display_name

        cam, note = with_image_size(cam, detected.image_size,
                                    display_name(detected.views[0].source), display_name(camera))
        typer.echo(note, err=True)
    result = core.check_detected(cam, detected, the_board, camera)
    if as_json:
        typer.echo(json.dumps({
            "camera": camera, "rms_px": result.rms_px, "recorded_rms_px": result.recorded_rms_px,
            "verdict": result.verdict, "advice": list(result.advice),
            "views": [{"source": v.source, "corners": v.corners, "rms_px": v.rms_px}
                      for v in result.views],
            "unusable": [{"source": r.source, "reason": r.reason} for r in result.unusable]},
            indent=2))
        return
    from vlcli.commands.console import display_name, name_column, print_table, say, table

    t = table(f"{display_name(camera)} on {len(detected.views)} new images")
    name_column(t, "view")
    for column in ("corners", "error px"):
        t.add_column(column, justify="right")
    for v in result.views:
        t.add_row(display_name(v.source), str(v.corners), f"{v.rms_px:.3f}")
    for r in result.unusable:
        t.add_row(display_name(r.source), "-", r.reason)
    print_table(t)
    recorded = (f" (calibrated at {result.recorded_rms_px:.3f} px)"
                if result.recorded_rms_px is not None else "")
    say(f"RMS reprojection error {result.rms_px:.3f} px on {len(result.views)} "
        f"views{recorded}: {result.verdict}")
    for line in result.advice:
        say(f"  - {line}")


def _read(inputs: list[str], board, video_step: int):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from vlcli.calibration import run as core
    from vlcli.calibration.inputs import Frames, expand
    from vlcli.commands.console import console

    frames = Frames(expand(inputs), video_step)
    total = frames.estimated_count()
    err = console(stderr=True)
    progress = Progress(TextColumn("reading"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.description}", markup=False), console=err,
                        transient=True, disable=not err.is_terminal)

    def tracked():
        with progress:
            task = progress.add_task("", total=total)
            for frame in frames:
                progress.update(task, advance=1, description=Path(frame[0]).name)
                yield frame

    return core.detect_frames(tracked(), board)


def _live(spec: str, board, views: int, seconds: float | None):
    from vlcli.calibration import run as core
    from vlcli.calibration.capture import has_display, live_frames, open_live

    source = open_live(spec)
    display = has_display()
    if not display:
        typer.echo("no display: views are kept automatically when the board is still and "
                   "somewhere new (Ctrl-C to stop early)", err=True)
    try:
        kept = live_frames(source, views_wanted=views, board=board, max_seconds=seconds,
                           display=display,
                           on_keep=lambda n, source, note: typer.echo(
                               f"kept view {n}/{views}" + (f": {note}" if note else ""),
                               err=True))
    finally:
        source.close()
    return core.detected_from_live(kept)


def _outcome_json(outcome, output: Path, written: list[Path]) -> dict:
    cam, cal, q = outcome.camera, outcome.calibration, outcome.quality
    return {
        "output": str(output), "report": [str(p) for p in written],
        "board": outcome.board.describe(), "model": outcome.model,
        "camera": {"width_px": cam.width_px, "height_px": cam.height_px, "fx": cam.fx,
                   "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
                   "distortion": list(cam.distortion), "distortion_model":
                   cam.ros_distortion_model},
        "rms_px": cal.solution.rms_px, "std": cal.solution.std,
        # the one object: the distance where the model is least sure (largest p95);
        # every distance asked for in the list beside it
        "projection_uncertainty_px": max((u.as_json() for u in outcome.uncertainty),
                                         key=lambda u: u["p95"], default=None),
        "projection_uncertainty_by_distance_px": [u.as_json() for u in outcome.uncertainty],
        "cross_validation": None if outcome.crossval is None else outcome.crossval.as_json(),
        "board_warp_mm": None if outcome.warp is None else {
            "centre": outcome.warp.centre_mm, "x": 1000 * outcome.warp.w_m[0],
            "y": 1000 * outcome.warp.w_m[1], "std_x": 1000 * outcome.warp.std_m[0],
            "std_y": 1000 * outcome.warp.std_m[1]},
        "verdict": q.verdict, "advice": list(q.advice), "undetermined": list(q.undetermined),
        "held_at_0": list(cal.solution.fixed),
        "views": [{"source": v.source, "corners": v.count, "rms_px": float(e)}
                  for v, e in zip(cal.views, cal.solution.per_view_rms_px)],
        "rejected": [{"source": r.source, "kind": r.kind, "reason": r.reason,
                      "rms_px": r.rms_px} for r in outcome.unusable + cal.rejected],
        "dropped_corners": [{"source": d.source, "corner_id": d.corner_id,
                             "residual_px": d.residual_px, "limit_px": d.limit_px}
                            for d in cal.dropped],
    }


def _print_outcome(outcome, output: Path, fmt: str, written: list[Path]) -> None:
    from vlcli.commands.console import display_name, name_column, print_table, say, styled, table

    cam, cal, q = outcome.camera, outcome.calibration, outcome.quality
    views = table(f"views of the {outcome.board.describe()}")
    name_column(views, "view")
    for column in ("corners", "error px"):
        views.add_column(column, justify="right")
    views.add_column("status")
    dropped: dict[str, list] = {}
    for d in cal.dropped:
        dropped.setdefault(d.source, []).append(d)
    for v, e in zip(cal.views, cal.solution.per_view_rms_px):
        views.add_row(display_name(v.source), str(v.count), f"{e:.3f}",
                      "used" + _dropped_text(dropped.get(v.source, [])))
    counts = {v.source: str(v.count) for v in outcome.detected.views}
    for r in cal.rejected:
        views.add_row(display_name(r.source), counts.get(r.source, ""),
                      "" if r.rms_px is None else f"{r.rms_px:.3f}",
                      styled(("rejected", "red"), f": {r.reason}"))
    for r in outcome.unusable:
        views.add_row(display_name(r.source), counts.get(r.source, ""), "",
                      f"unusable: {r.reason}")
    print_table(views)

    std = cal.solution.std
    params = table(f"{outcome.model} camera, {cam.width_px}x{cam.height_px}")
    params.add_column("parameter")
    params.add_column("value", justify="right")
    params.add_column("± std", justify="right")
    for name in ("fx", "fy", "cx", "cy"):
        params.add_row(f"{name} (px)", f"{getattr(cam, name):.3f}", f"{std[name]:.3f}")
    names = [n for n in std if n not in ("fx", "fy", "cx", "cy")]
    for name, value in zip(names, cam.distortion):
        sigma = "held at 0" if name in cal.solution.fixed else f"{std[name]:.6f}"
        params.add_row(name, f"{value:.6f}", styled(sigma, (" not determined", "red"))
                       if name in q.undetermined else sigma)
    print_table(params)
    unc = table("projection uncertainty (px, worst direction)")
    for column in ("world point at", "centre", "worst corner", "95 %"):
        unc.add_column(column, justify="right")
    for u in outcome.uncertainty:
        unc.add_row("infinity" if u.at_m is None else f"{u.at_m:g} m", f"{u.center_px:.3f}",
                    f"{u.worst_corner_px:.3f}", f"{u.p95_px:.3f}")
    print_table(unc)
    if outcome.warp is not None:
        w = outcome.warp
        say(f"board warp: {w.centre_mm:.3f} mm at the centre (x {1000 * w.w_m[0]:.3f} ± "
            f"{1000 * w.std_m[0]:.3f} mm, y {1000 * w.w_m[1]:.3f} ± {1000 * w.std_m[1]:.3f} mm)")
    xv = outcome.crossval
    if xv is not None:
        say(f"cross-validation: two halves ({xv.views[0]} and {xv.views[1]} views) project "
            f"{xv.diff_rms_px:.3f} px apart (RMS where corners were seen), their uncertainty "
            f"explains {xv.predicted_rms_px:.3f} px")
    n_dropped = len(cal.dropped)
    corners = (f", {n_dropped} corner{'s' if n_dropped > 1 else ''} dropped" if n_dropped
               else "")
    say(f"RMS reprojection error {cal.solution.rms_px:.3f} px over {len(cal.views)} "
        f"views ({len(cal.rejected)} rejected, {len(outcome.unusable)} unusable{corners})")
    say("verdict: ", (q.verdict, "bold"))
    for line in q.advice:
        say(f"  - {line}")
    say(f"wrote {display_name(output)} "
        f"({'ROS camera_info' if fmt == 'ros' else 'OpenCV'} YAML)")
    for path in written:
        say(f"wrote {display_name(path)}")
        if path.suffix == ".vnl":
            from vlcli.calibration.mrcal_io import mrcal_command

            say(f"  check vl against mrcal: {mrcal_command(outcome.board, cam, path.name)}")


def _dropped_text(dropped: list) -> str:
    """``, corners 7 (3.1 px), 30 (2.2 px) dropped: beyond 0.43 px`` for a view's table row."""
    if not dropped:
        return ""
    listed = ", ".join(f"{d.corner_id} ({d.residual_px:.2f} px)" for d in dropped)
    noun = "corner" if len(dropped) == 1 else "corners"
    return f", {noun} {listed} dropped: beyond the corner noise's {dropped[-1].limit_px:.2f} px"


def register(app: typer.Typer) -> None:
    group = typer.Typer(cls=_CalibrateGroup, help="Calibrate a camera from views of a board "
                        "(vl calibrate INPUT... -o camera.yaml), or check a calibration "
                        "(vl calibrate check CAMERA INPUT...).",
                        context_settings={"help_option_names": ["-h", "--help"]})
    group.command(_DEFAULT, cls=_DefaultCommand, hidden=True)(calibrate)
    group.command("check")(check)
    app.add_typer(group, name="calibrate")
