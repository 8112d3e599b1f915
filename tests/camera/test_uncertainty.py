"""The projection-uncertainty map a camera file keeps (issue 20): written, read back in both
formats, interpolated, and refused when it is not a map."""

import numpy as np
import pytest

from vlcli.camera import CameraModel
from vlcli.camera.file import load_camera, save_camera
from vlcli.camera.uncertainty import (
    GRID_FIELD,
    format_grid,
    grid_nodes,
    grid_of,
    local_camera_px,
    parse_grid,
)
from vlcli.errors import InputError


def planar_values(cols=5, rows=4, w=640, h=480):
    nodes = grid_nodes(w, h, cols, rows)
    return (0.1 + 0.002 * nodes[:, 0] + 0.001 * nodes[:, 1]).reshape(rows, cols)


def test_the_map_interpolates_a_plane_exactly_and_clamps_outside_the_image():
    grid = parse_grid(format_grid(planar_values()), 640, 480)
    pixels = np.array([[0.0, 0.0], [123.4, 77.7], [639.0, 479.0], [320.0, 240.0]])
    np.testing.assert_allclose(grid.at(pixels), 0.1 + 0.002 * pixels[:, 0] + 0.001 * pixels[:, 1],
                               rtol=1e-3)
    assert grid.at([[-50.0, -50.0]])[0] == pytest.approx(0.1, rel=1e-3)


@pytest.mark.parametrize("fmt, name", [("ros", "c.yaml"), ("opencv", "c.yml")])
def test_the_map_survives_both_camera_formats(fmt, name, tmp_path):
    cam = CameraModel(640, 480, 500.0, 500.0, 319.5, 239.5, name="c",
                      metadata={GRID_FIELD: format_grid(planar_values()),
                                "projection_sigma_px": 0.5})
    save_camera(cam, tmp_path / name, fmt)
    grid = grid_of(load_camera(tmp_path / name))
    np.testing.assert_allclose(grid.values_px, planar_values(), rtol=1e-3)


def test_the_local_figure_replaces_the_files_scalar():
    cam = CameraModel(640, 480, 500.0, 500.0, 319.5, 239.5, name="c",
                      metadata={GRID_FIELD: format_grid(np.full((3, 3), 2.0)),
                                "projection_sigma_px": 0.5})
    base = np.hypot(0.3, 0.5)  # e.g. the rms part and the scalar
    assert local_camera_px(cam, grid_of(cam), base, [[10.0, 10.0]]) == pytest.approx(
        np.hypot(0.3, 2.0))
    assert local_camera_px(cam, None, base, [[10.0, 10.0]]) == base


@pytest.mark.parametrize("text, message", [
    ("3x3 1 2 3", "3x3 needs 9 values, got 3"),
    ("1x3 1 2 3", "at least 2x2"),
    ("axb 1 2", "is not a grid"),
    ("2x2 1 2 nan 1", "from 0 to 50"),
    ("2x2 1 2 -1 1", "from 0 to 50"),
])
def test_a_bad_map_is_refused_naming_the_field(text, message, tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, "
                    "data: [500, 0, 320, 0, 500, 240, 0, 0, 1]}\n"
                    f"vl: {{projection_sigma_grid: '{text}'}}\n")
    with pytest.raises(InputError) as err:
        load_camera(path)
    assert message in str(err.value) and "vl.projection_sigma_grid" in str(err.value)


def test_an_unbounded_value_is_written_as_the_most_a_file_states():
    values = np.array([[0.1, np.nan], [np.inf, 80.0]])
    grid = parse_grid(format_grid(values), 640, 480)
    np.testing.assert_allclose(grid.values_px, [[0.1, 50.0], [50.0, 50.0]])
