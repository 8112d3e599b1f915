"""``vl locate``: where the camera was, in the pad frame, for each image (docs/locate.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

UNCALIBRATED = ("uncalibrated: no camera file, so the planar path: the focal length is estimated "
                "from each image's pad homography (square pixels, principal point at the image "
                "centre, lens distortion ignored); refused where the view does not determine "
                "it (looking almost straight down: give --focal-px, --fov-deg or --camera)")
UNCALIBRATED_GIVEN = ("uncalibrated: no camera file, so the planar path with the focal length "
                      "given (principal point at the image centre, lens distortion ignored)")


def locate(
    images: Annotated[Optional[list[str]], typer.Argument(
        metavar="IMAGE", help="Image files, folders, globs (quote them: 'frames/*.png') or "
                              "video files (every frame).",
        show_default=False)] = None,
    pad: Annotated[str, typer.Option(
        help="A built-in pad name (see `vl plugins`) or a pad YAML file.")] = "aruco-8",
    camera: Annotated[Optional[str], typer.Option(
        help="Camera file (ROS or OpenCV YAML) or preset (seed-002, generic-720p). Without one, "
             "the uncalibrated planar path.", show_default=False)] = None,
    detector: Annotated[str, typer.Option(help="Detector plugin: aruco or squares.")] = "aruco",
    estimator: Annotated[Optional[str], typer.Option(
        help="Estimator plugin: joint, lmve, ippe, area, planar (default: joint with a camera "
             "file, planar without).", show_default=False)] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="One JSON object per line per image (docs/locate.md).")] = False,
    annotate: Annotated[Optional[Path], typer.Option(
        help="Directory for copies of the images with markers, pad axes and pose drawn on them.",
        show_default=False)] = None,
    points: Annotated[Optional[Path], typer.Option(
        help="Seed 000's mode: a CSV x_m,y_m,u_px,v_px of ground references and (x_m, y_m "
             "empty) image points to position on the ground; also the camera's position. A "
             "frame (or t_s) column: one position per frame.", show_default=False)] = None,
    height_m: Annotated[Optional[float], typer.Option(
        help="With --points: the camera's height above the references' plane, metres "
             "(constant-altitude mode).", show_default=False)] = None,
    focal_px: Annotated[Optional[float], typer.Option(
        help="Without a camera file: the focal length, pixels (else estimated from the view, "
             "refused where it is not observable).", show_default=False)] = None,
    fov_deg: Annotated[Optional[float], typer.Option(
        help="Without a camera file: the horizontal field of view, degrees (instead of "
             "--focal-px).", show_default=False)] = None,
    image_size_px: Annotated[Optional[str], typer.Option(
        help="With --points and no camera file: the image size WIDTHxHEIGHT in pixels (the "
             "principal point is taken at its centre).", show_default=False)] = None,
) -> None:
    """Locate the camera in the pad frame: position (m), roll/pitch/yaw (deg), the markers
    used. Exit status 0: every image located; 1: some had no pad; 2: bad input."""
    from vlcli.errors import InputError

    if points is not None:
        if images:
            raise InputError("give either images or --points, not both")
        _points(points, as_json, _camera_request(camera, height_m, focal_px, fov_deg,
                                                 image_size_px))
        return
    if not images:
        raise InputError("no images given (vl locate IMAGE... or --points CSV)")
    for name, value in (("--height-m", height_m), ("--image-size-px", image_size_px)):
        if value is not None:
            raise InputError(f"{name} is for --points; an image gives its own size",
                             field=name) if name == "--image-size-px" else \
                InputError(f"{name} is for --points (the camera's position from ground "
                           "references)", field=name)
    options = {k: v for k, v in (("focal_px", focal_px), ("fov_deg", fov_deg)) if v is not None}
    if options and (camera is not None or estimator not in (None, "planar")):
        raise InputError("--focal-px and --fov-deg are for the uncalibrated planar path (no "
                         "--camera, --estimator planar)")
    if annotate is not None and annotate.exists() and not annotate.is_dir():
        raise InputError("exists and is not a directory", source=str(annotate),
                         field="--annotate")
    raise typer.Exit(_images(images, pad, camera, detector, estimator, as_json, annotate,
                             options))


def _images(images, pad_spec, camera_spec, detector, estimator, as_json, annotate_dir,
            options=None) -> int:
    from vlcli.camera.file import load_camera
    from vlcli.cli import report_error
    from vlcli.commands.console import display_name
    from vlcli.pipeline.inputs import read_all
    from vlcli.pad.resolve import resolve_pad
    from vlcli.pipeline.locate import Locator, exit_status

    pad = resolve_pad(pad_spec)
    camera = load_camera(camera_spec) if camera_spec is not None else None
    items = read_all(images)
    if camera is not None and not camera.size_known:
        items, camera = _size_from_first_image(items, camera, camera_spec)
    locator = Locator(pad, camera, detector, estimator, camera_label=camera_spec,
                      estimator_options=options or {})
    if camera is None:
        typer.echo(UNCALIBRATED if not options else UNCALIBRATED_GIVEN, err=True)
    results, taken = [], set()
    table = None if as_json else _Table(locator)
    for item in items:
        result = locator.locate(item)
        results.append(result)
        if result.error is not None:
            report_error(f"{display_name(result.image)}: {result.error}")
        for note in result.pose.notes if result.pose is not None and result.rejected_ids else ():
            if " rejected: " in note:  # the validity gate dropped markers: say which and why
                typer.echo(f"{display_name(result.image)}: {note}", err=True)
        if as_json:
            typer.echo(json.dumps(result.to_json()))
        else:
            table.add(result)
        if annotate_dir is not None and item.image is not None:
            from vlcli.pipeline.annotate import annotate, output_path, write_image

            write_image(output_path(annotate_dir, result.image, taken),
                        annotate(item.image, result, pad, camera))
    if table is not None:
        table.show()
    missing = [display_name(r.image) + (f" ({r.reason})" if r.detections else "")
               for r in results if r.error is None and not r.found]
    if missing:
        typer.echo(f"no pad found in {len(missing)} of {len(results)} image(s): "
                   + ", ".join(missing), err=True)
    return exit_status(results)


def _size_from_first_image(items, camera, camera_spec):
    """A camera file without an image size takes the first readable image's, and says so."""
    import itertools

    from vlcli.camera import with_image_size
    from vlcli.commands.console import display_name

    held = []
    for item in items:
        held.append(item)
        if item.image is not None:
            h, w = item.image.shape[:2]
            camera, note = with_image_size(camera, (w, h), display_name(item.name),
                                           display_name(camera_spec))
            typer.echo(note, err=True)
            break
    return itertools.chain(held, items), camera


class _Table:
    """The rich table, one row per image."""

    def __init__(self, locator) -> None:
        from rich import box

        from vlcli.commands.console import name_column, table

        title = f"vl locate: pad {locator.pad.name}, detector {locator.detector_name}, " \
                f"estimator {locator.estimator_name}"
        self.table = table(title + ("" if locator.calibrated else " (uncalibrated)"),
                           caption="camera position in the pad frame; angles: docs/frames.md",
                           box=box.SIMPLE_HEAD)
        name_column(self.table, "image")
        for name in ("x m", "y m", "z m", "roll deg", "pitch deg", "yaw deg"):
            self.table.add_column(name, justify="right")
        self.table.add_column("markers", overflow="fold")
        self.table.add_column("rejected", overflow="fold")
        self.table.add_column("reproj px", justify="right")
        self.table.add_column("estimator")

    def add(self, r) -> None:
        from vlcli.commands.console import display_name

        image = display_name(r.image)
        if r.pose is None:  # the reason is on stderr
            why = "error" if r.error else "no pad" if not r.detections \
                else "refused" if r.rejected_ids else "no pose"
            self.table.add_row(image, "-", "-", "-", "-", "-", "-", why,
                               ",".join(map(str, r.rejected_ids)) or "-", "-", r.estimator)
            return
        x, y, z = r.position_m
        roll, pitch, yaw = r.rpy_deg
        self.table.add_row(image, f"{x:.3f}", f"{y:.3f}", f"{z:.3f}", f"{roll:.1f}",
                           f"{pitch:.1f}", f"{yaw:.1f}", ",".join(map(str, r.pose.marker_ids)),
                           ",".join(map(str, r.rejected_ids)) or "-",
                           f"{r.pose.reprojection_px:.2f}", r.pose.estimator)

    def show(self) -> None:
        from vlcli.commands.console import print_table

        print_table(self.table)


def _camera_request(camera_spec, height_m, focal_px, fov_deg, image_size_px):
    """What --points is to find the camera with: the options, checked against each other."""
    from vlcli.camera.file import load_camera
    from vlcli.errors import InputError
    from vlcli.estimation.focal import focal_from_fov_px
    from vlcli.pipeline.points_csv import CameraRequest

    given = [n for n, v in (("--camera", camera_spec), ("--height-m", height_m),
                            ("--focal-px", focal_px), ("--fov-deg", fov_deg)) if v is not None]
    if len(given) > 1:
        raise InputError(f"give one of --camera, --height-m, --focal-px, --fov-deg, not "
                         f"{' and '.join(given)}")
    size = None
    if image_size_px is not None:
        try:
            w, h = (int(v) for v in image_size_px.lower().split("x"))
            if w <= 0 or h <= 0:
                raise ValueError
        except ValueError:
            raise InputError(f"{image_size_px!r} is not WIDTHxHEIGHT in pixels (e.g. 1280x720)",
                             field="--image-size-px") from None
        size = (w, h)
    if focal_px is not None and not (math.isfinite(focal_px) and focal_px > 0):
        raise InputError(f"the focal length must be positive, got {focal_px:g} px",
                         field="--focal-px")
    if fov_deg is not None:
        if not 0 < fov_deg < 180:
            raise InputError(f"the field of view must be between 0 and 180 deg, got {fov_deg:g}",
                             field="--fov-deg")
        if size is None:
            raise InputError("--fov-deg needs the image width (--image-size-px WxH)",
                             field="--fov-deg")
        focal_px = focal_from_fov_px(fov_deg, size[0])
    camera = load_camera(camera_spec) if camera_spec is not None else None
    return CameraRequest(height_m, camera, focal_px, size)


def _points(path: Path, as_json: bool, request) -> None:
    import numpy as np

    from vlcli.pipeline.points_csv import locate_points, read_points

    results = [locate_points(t, request) for t in read_points(path)]  # all checked first
    if as_json:
        for result in results:
            typer.echo(json.dumps(result.to_json()))
        return
    if len(results) > 1:
        _track(results)
        return
    from vlcli.commands.console import print_table, say, table

    (result,) = results
    say("Homography, image pixels (u, v, 1) to ground metres (x, y, 1):")
    for row in result.H:
        say("  " + "  ".join(f"{v: .6e}" for v in row))
    say(f"RMS reprojection error of the references: {result.rms_px:.3f} px")
    t = result.table
    residual_px = np.hypot(*result.residuals_px.T)
    shown = _shown(residual_px, "references, the largest residuals")
    refs = table("References", caption=shown[1])
    for name in ("name", "x m", "y m", "u px", "v px", "residual px", "residual m"):
        refs.add_column(name, justify="left" if name == "name" else "right")
    for i in shown[0]:
        w, p, rm = t.world_xy_m[i], t.image_uv_px[i], result.residuals_m[i]
        refs.add_row(t.reference_names[i], f"{w[0]:g}", f"{w[1]:g}", f"{p[0]:g}", f"{p[1]:g}",
                     f"{residual_px[i]:.3f}", f"{(rm @ rm) ** 0.5:.4f}")
    print_table(refs)
    if len(t.query_uv_px):
        rows, caption = _shown(np.zeros(len(t.query_uv_px)), "points, the first")
        pts = table("Points on the ground", caption=caption)
        for name in ("name", "u px", "v px", "x m", "y m"):
            pts.add_column(name, justify="left" if name == "name" else "right")
        for i in rows:
            p, xy = t.query_uv_px[i], result.query_xy_m[i]
            cells = [f"{v:.4f}" if math.isfinite(v) else "beyond the horizon" for v in xy]
            pts.add_row(t.query_names[i], f"{p[0]:g}", f"{p[1]:g}", *cells)
        print_table(pts)
    c = result.camera_position
    if c is None:
        say(result.camera_reason, stderr=True)
        return
    (x, y, h), (sx, sy, sh) = c.position_m, c.sigma_m
    say(f"Camera ({c.method}): x {x:.4f} m, y {y:.4f} m, h {h:.4f} m; sigma "
        f"{sx:.4f}, {sy:.4f}, {sh:.4f} m" + (f"; {c.note}" if c.note else ""))


TABLE_ROWS = 50  # rows a points table prints; --json gives every one


def _shown(worst, what: str):
    """The rows to print (file order): all, or the ``TABLE_ROWS`` with the largest ``worst``
    (the first ones when all are equal), and the caption that says so."""
    import numpy as np

    if len(worst) <= TABLE_ROWS:
        return range(len(worst)), None
    rows = np.sort(np.argsort(-np.asarray(worst), kind="stable")[:TABLE_ROWS])
    return rows, f"{TABLE_ROWS} of {len(worst)} {what}; --json lists every one"


def _track(results) -> None:
    """A sequence: one row per frame."""
    from vlcli.commands.console import print_table, say, table

    track = table("Camera track", caption="ground projection x, y and height h in the "
                  "references' frame")
    for name in ("frame", "t s", "refs", "rms px", "x m", "y m", "h m", "sigma m", "method"):
        track.add_column(name, justify="left" if name in ("frame", "method") else "right")
    for r in results:
        t, c = r.table, r.camera_position
        head = [t.frame or "", "" if t.t_s is None else f"{t.t_s:g}", str(len(t.world_xy_m)),
                f"{r.rms_px:.3f}"]
        if c is None:
            track.add_row(*head, "-", "-", "-", "-", "refused")
            say(f"{t.label}: {r.camera_reason}", stderr=True)
            continue
        track.add_row(*head, *(f"{v:.4f}" for v in c.position_m),
                      ", ".join(f"{v:.4f}" for v in c.sigma_m), c.method)
    print_table(track)


def register(app: typer.Typer) -> None:
    app.command("locate")(locate)
