"""``vl locate``: where the camera was, in the pad frame, for each image (docs/locate.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import typer

UNCALIBRATED = ("uncalibrated: no camera file, so the planar path: the focal length is estimated "
                "from each image's pad homography (square pixels, principal point at the image "
                "centre, lens distortion ignored)")


def locate(
    images: Annotated[Optional[list[str]], typer.Argument(
        metavar="IMAGE", help="Image files, globs (quote them: 'frames/*.png') or video files (every frame).",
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
             "empty) image points to position on the ground.", show_default=False)] = None,
) -> None:
    """Locate the camera in the pad frame: position (m), roll/pitch/yaw (deg), the markers
    used. Exit status 0: every image located; 1: some had no pad; 2: bad input."""
    from vlcli.errors import InputError

    if points is not None:
        if images:
            raise InputError("give either images or --points, not both")
        _points(points, as_json)
        return
    if not images:
        raise InputError("no images given (vl locate IMAGE... or --points CSV)")
    if annotate is not None and annotate.exists() and not annotate.is_dir():
        raise InputError("exists and is not a directory", source=str(annotate),
                         field="--annotate")
    raise typer.Exit(_images(images, pad, camera, detector, estimator, as_json, annotate))


def _images(images, pad_spec, camera_spec, detector, estimator, as_json, annotate_dir) -> int:
    from vlcli.camera.file import load_camera
    from vlcli.cli import report_error
    from vlcli.pipeline.locate import Locator, exit_status
    from vlcli.pad.resolve import resolve_pad

    pad = resolve_pad(pad_spec)
    camera = load_camera(camera_spec) if camera_spec is not None else None
    locator = Locator(pad, camera, detector, estimator, camera_label=camera_spec)
    if camera is None:
        typer.echo(UNCALIBRATED, err=True)
    results, taken = [], set()
    table = None if as_json else _Table(locator)
    for item, result in locator.run(images):
        results.append(result)
        if result.error is not None:
            report_error(f"{result.image}: {result.error}")
        for note in result.pose.notes if result.pose is not None and result.rejected_ids else ():
            if " rejected: " in note:  # the validity gate dropped markers: say which and why
                typer.echo(f"{result.image}: {note}", err=True)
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
    missing = [r.image + (f" ({r.reason})" if r.detections else "")
               for r in results if r.error is None and not r.found]
    if missing:
        typer.echo(f"no pad found in {len(missing)} of {len(results)} image(s): "
                   + ", ".join(missing), err=True)
    return exit_status(results)


class _Table:
    """The rich table, one row per image."""

    def __init__(self, locator) -> None:
        from rich import box
        from rich.table import Table

        title = f"vl locate: pad {locator.pad.name}, detector {locator.detector_name}, " \
                f"estimator {locator.estimator_name}"
        self.table = Table(title=title + ("" if locator.calibrated else " (uncalibrated)"),
                           caption="camera position in the pad frame; angles: docs/frames.md",
                           box=box.SIMPLE_HEAD)
        self.table.add_column("image", overflow="fold")
        for name in ("x m", "y m", "z m", "roll deg", "pitch deg", "yaw deg"):
            self.table.add_column(name, justify="right")
        self.table.add_column("markers", overflow="fold")
        self.table.add_column("rejected", overflow="fold")
        self.table.add_column("reproj px", justify="right")
        self.table.add_column("estimator")

    def add(self, r) -> None:
        if r.pose is None:  # the reason is on stderr
            why = "error" if r.error else "no pad" if not r.detections \
                else "refused" if r.rejected_ids else "no pose"
            self.table.add_row(r.image, "-", "-", "-", "-", "-", "-", why,
                               ",".join(map(str, r.rejected_ids)) or "-", "-", r.estimator)
            return
        x, y, z = r.position_m
        roll, pitch, yaw = r.rpy_deg
        self.table.add_row(r.image, f"{x:.3f}", f"{y:.3f}", f"{z:.3f}", f"{roll:.1f}",
                           f"{pitch:.1f}", f"{yaw:.1f}", ",".join(map(str, r.pose.marker_ids)),
                           ",".join(map(str, r.rejected_ids)) or "-",
                           f"{r.pose.reprojection_px:.2f}", r.pose.estimator)

    def show(self) -> None:
        _console().print(self.table)


def _console():
    """Rich's console; written to a file or pipe it is wide, so that no number is cut short."""
    from rich.console import Console

    console = Console()
    return console if console.is_terminal else Console(width=200)


def _points(path: Path, as_json: bool) -> None:
    from vlcli.pipeline.points_csv import locate_points, read_points

    result = locate_points(read_points(path))
    if as_json:
        typer.echo(json.dumps(result.to_json()))
        return
    from rich.table import Table

    console = _console()
    console.print("Homography, image pixels (u, v, 1) to ground metres (x, y, 1):")
    for row in result.H:
        console.print("  " + "  ".join(f"{v: .6e}" for v in row))
    console.print(f"RMS reprojection error of the references: {result.rms_px:.3f} px")
    refs = Table(title="References")
    for name in ("name", "x m", "y m", "u px", "v px", "residual px", "residual m"):
        refs.add_column(name, justify="left" if name == "name" else "right")
    t = result.table
    for n, w, p, rp, rm in zip(t.reference_names, t.world_xy_m, t.image_uv_px,
                               result.residuals_px, result.residuals_m):
        refs.add_row(n, f"{w[0]:g}", f"{w[1]:g}", f"{p[0]:g}", f"{p[1]:g}",
                     f"{(rp @ rp) ** 0.5:.3f}", f"{(rm @ rm) ** 0.5:.4f}")
    console.print(refs)
    if len(t.query_uv_px):
        pts = Table(title="Points on the ground")
        for name in ("name", "u px", "v px", "x m", "y m"):
            pts.add_column(name, justify="left" if name == "name" else "right")
        for n, p, xy in zip(t.query_names, t.query_uv_px, result.query_xy_m):
            shown = [f"{v:.4f}" if math.isfinite(v) else "beyond the horizon" for v in xy]
            pts.add_row(n, f"{p[0]:g}", f"{p[1]:g}", *shown)
        console.print(pts)


def register(app: typer.Typer) -> None:
    app.command("locate")(locate)
