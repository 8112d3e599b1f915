"""mrcal's files, so a user can check vl against mrcal in one command: the corners file
(``corners.vnl``, read by ``mrcal-calibrate-cameras --corners-cache``) both ways, and a camera
as an mrcal ``.cameramodel``.

A corners file is a vnlog: ``# filename x y level``, then for every image one row per board
corner, the board's inner corners row by row (x fastest, as vl's corner ids count them); a
corner not seen is ``- - -``. ``mrcal-calibrate-cameras`` then takes ``--object-spacing`` (the
square, m), ``--object-width-n`` and ``--object-height-n`` (the inner corners across and
down): :func:`mrcal_command` prints the whole command.
"""

from __future__ import annotations

import math
import re

import numpy as np

from vlcli.calibration.views import BoardView
from vlcli.camera import FISHEYE, CameraModel
from vlcli.errors import InputError
from vlcli.pad.board import Board

HEADER = "# filename x y level"
# vl's models as mrcal names them; mrcal 2.x has no OpenCV-equidistant fisheye model.
LENSMODELS = {5: "LENSMODEL_OPENCV5", 8: "LENSMODEL_OPENCV8"}


def corners_text(views: list[BoardView], board: Board) -> str:
    """The corners file of ``views`` (views without a board are left out)."""
    nx, ny = board.inner_corners
    lines = [HEADER]
    for view in views:
        if view.count == 0:
            continue
        name = view.source
        if not name or re.search(r"\s", name):
            raise InputError("an mrcal corners file cannot name an image with a space in it",
                             source=name)
        rows = [f"{name} - - -"] * (nx * ny)
        for i, (x, y) in zip(view.ids, view.corners_px):
            rows[int(i)] = f"{name} {x:.6f} {y:.6f} 0"
        lines.extend(rows)
    return "\n".join(lines) + "\n"


def read_corners(text: str, board: Board, image_size: tuple[int, int],
                 source: str = "corners.vnl") -> list[BoardView]:
    """The views a corners file gives, one per image, in file order; each row checked."""
    nx, ny = board.inner_corners
    points = board.corners_board_m()
    rows: dict[str, list[tuple[int, float, float]]] = {}
    counts: dict[str, int] = {}
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split()
        where = f"{source}:{number}"
        if len(fields) not in (3, 4):
            raise InputError(f"{line.strip()!r}: a row is 'filename x y level'", source=where)
        name = fields[0]
        k = counts.get(name, 0)
        counts[name] = k + 1
        if k >= nx * ny:
            raise InputError(f"{name} has more than the board's {nx * ny} corners ({nx}x{ny}): "
                             "check the board options", source=where)
        rows.setdefault(name, [])
        if "-" in fields[1:3] or (len(fields) == 4 and fields[3] == "-"):
            continue
        try:
            x, y = float(fields[1]), float(fields[2])
            level = float(fields[3]) if len(fields) == 4 else 0.0
        except ValueError:
            raise InputError(f"{line.strip()!r}: x, y and level must be numbers or '-'",
                             source=where) from None
        if not (math.isfinite(x) and math.isfinite(y)) or level < 0:
            continue  # mrcal: a negative level is a corner not seen
        rows[name].append((k, x, y))
    for name, n in counts.items():
        if n != nx * ny:
            raise InputError(f"{name} has {n} rows, the board has {nx * ny} corners "
                             f"({nx}x{ny}): check the board options", source=source)
    views = []
    for name, found in rows.items():
        ids = np.array([k for k, _, _ in found], dtype=int)
        px = np.array([[x, y] for _, x, y in found], dtype=float).reshape(-1, 2)
        views.append(BoardView(name, image_size, ids, px, points[ids]))
    return views


def mrcal_command(board: Board, camera: CameraModel, corners_file: str) -> str:
    """The ``mrcal-calibrate-cameras`` command that calibrates from ``corners_file``."""
    nx, ny = board.inner_corners
    model = lensmodel(camera) or "LENSMODEL_OPENCV8"
    return (f"mrcal-calibrate-cameras --corners-cache {corners_file} --lensmodel {model} "
            f"--focal {camera.fx:.0f} --object-spacing {board.square_m:g} --object-width-n {nx} "
            f"--object-height-n {ny} --imagersize {camera.width_px} {camera.height_px} '*'")


def lensmodel(camera: CameraModel) -> str | None:
    if camera.model == FISHEYE:
        return None
    return LENSMODELS.get(len(camera.D))


def cameramodel_text(camera: CameraModel) -> str:
    """``camera`` as an mrcal ``.cameramodel`` (a Python literal; extrinsics at the origin)."""
    model = lensmodel(camera)
    if model is None:
        raise InputError("mrcal has no model for OpenCV's fisheye (equidistant) lens: write "
                         "the camera as YAML only", field="--cameramodel")
    intrinsics = [camera.fx, camera.fy, camera.cx, camera.cy, *camera.D]
    return ("# generated by vl\n{\n"
            f"    'lensmodel': '{model}',\n"
            f"    'intrinsics': [ {', '.join(repr(float(v)) for v in intrinsics)} ],\n"
            "    'extrinsics': [ 0.0, 0.0, 0.0, 0.0, 0.0, 0.0 ],\n"
            f"    'imagersize': [ {camera.width_px}, {camera.height_px} ],\n"
            "}\n")
