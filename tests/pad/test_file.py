"""Pad files: the built-in pads, validation messages, and the YAML round trip."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from vlcli.camera.file import load_camera
from vlcli.errors import InputError
from vlcli.geometry import look_down_pose
from vlcli.pad.file import centre_black_ids, dump_pad, load_pad_file, pad_from_dict
from vlcli.pad.resolve import resolve_pad
from vlcli.synth.render import project


def write(tmp_path, data, name="pad.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def problems_of(tmp_path, data):
    with pytest.raises(InputError) as info:
        load_pad_file(write(tmp_path, data))
    return str(info.value)


def test_aruco_8_is_seed_002s_pad():
    pad = resolve_pad("aruco-8")
    sizes_mm = sorted(round(m.size_m * 1000, 3) for m in pad.markers)
    assert len(pad.markers) == 8 and len({m.id for m in pad.markers}) == 8
    assert sizes_mm[0] == 29 and sizes_mm[-1] == 135 and 120 in sizes_mm
    assert pad.dictionaries == ["DICT_6X6_250"]
    (ring,) = pad.rings
    assert ring.radius_m == pytest.approx(0.7)
    small = next(m for m in pad.markers if round(m.size_m * 1000) == 29)
    big = next(m for m in pad.markers if round(m.size_m * 1000) == 120)
    assert small.nested_in == big.id and small.center_m == big.center_m == (0.0, 0.0)
    for m in pad.markers:  # every marker lies inside the circle
        assert np.linalg.norm(m.outline_pad_m(m.quiet_zone_m), axis=1).max() < ring.inner_radius_m


def whole_markers_in_view(pad, camera, height_m, min_edge_px):
    pose = look_down_pose(0.0, 0.0, height_m)
    seen = []
    for m in pad.markers:
        px = project(m.corners_pad_m(), camera, pose)
        inside = (px[:, 0] >= 0).all() and (px[:, 0] <= camera.width_px - 1).all() \
            and (px[:, 1] >= 0).all() and (px[:, 1] <= camera.height_px - 1).all()
        edge = np.linalg.norm(px - np.roll(px, 1, axis=0), axis=1).min()
        if inside and edge >= min_edge_px:
            seen.append(m.id)
    return seen


@pytest.mark.parametrize("name, low_m, high_m", [("aruco-8", 0.05, 5.0), ("aruco-nested", 0.05, 20.0)])
def test_some_whole_marker_is_in_a_90_degree_view_at_every_height(name, low_m, high_m):
    pad = resolve_pad(name)
    camera = load_camera("generic-720p")  # 90 degrees diagonal
    for height in np.geomspace(low_m, high_m, 40):
        assert whole_markers_in_view(pad, camera, height, min_edge_px=15), f"nothing at {height:.3f} m"


def test_nested_squares_pattern_and_cue():
    pad = resolve_pad("nested-squares")
    (pattern,) = pad.nested_squares
    areas = [s * s for s in pattern.sizes_m]
    assert all(math.isclose(b / a, 0.25) for a, b in zip(areas, areas[1:]))
    squares = pattern.squares()
    assert [s.color for s in squares[:-1]] == ["black", "white"] * 3
    cue = squares[-1]
    # the cue is off every symmetry axis, so 90-degree rotations of the pattern are distinct
    assert cue.center_m[0] != 0 and cue.center_m[1] != 0
    assert cue.color == "white"  # it sits in the outer black band


def test_every_builtin_pad_round_trips(tmp_path):
    for name in ("aruco-8", "aruco-nested", "nested-squares", "aruco-single", "apriltag-single"):
        pad = resolve_pad(name)
        again = load_pad_file(write(tmp_path, dump_pad(pad), f"{name}.yaml"))
        assert again.markers == pad.markers
        assert again.rings == pad.rings and again.nested_squares == pad.nested_squares
        assert np.allclose(again.bounds_m, pad.bounds_m)


@settings(max_examples=60, deadline=None)
@given(marker_id=st.integers(0, 49), size_mm=st.floats(10, 500), x=st.floats(-1000, 1000),
       y=st.floats(-1000, 1000), rotation=st.floats(-180, 180))
def test_marker_geometry_round_trips(marker_id, size_mm, x, y, rotation):
    data = {"dictionary": "4x4_50", "markers": [
        {"id": marker_id, "size_mm": size_mm, "center_mm": [x, y], "rotation_deg": rotation}]}
    pad = pad_from_dict(data)
    (m,) = pad.markers
    corners = m.corners_pad_m()
    edges = np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1)
    assert np.allclose(edges, size_mm / 1000)
    assert np.allclose(corners[:, :2].mean(axis=0), [x / 1000, y / 1000])
    # top-left to top-right runs along the marker's rotated +x
    direction = corners[1, :2] - corners[0, :2]
    assert math.isclose(math.atan2(direction[1], direction[0]), math.radians(rotation),
                        abs_tol=1e-9) or math.isclose(abs(rotation), 180, abs_tol=1e-9)
    (again,) = pad_from_dict(yaml.safe_load(dump_pad(pad))).markers
    assert again.id == m.id and math.isclose(again.size_m, m.size_m, abs_tol=1e-9)  # files keep nm
    assert np.allclose(again.corners_pad_m(), corners, atol=1e-9)


def test_invalid_yaml_names_file_and_line(tmp_path):
    message = problems_of(tmp_path, "markers: [\n  {id: 1,\n")
    assert "pad.yaml" in message and "invalid YAML" in message and "line" in message


def test_every_problem_is_reported_with_field_and_value(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250", "colour": "red", "markers": [
        {"id": 300, "size_mm": 100, "center_mm": [0, 0]},
        {"id": 3, "size_mm": -5, "center_mm": [0, 0]},
        {"id": 4, "size_mm": 50, "center_mm": "middle"},
    ]})
    assert "3 problems" not in message  # there are four
    assert "colour: unknown field" in message
    assert "markers[0].id: 300 is outside DICT_6X6_250 (ids 0-249)" in message
    assert "markers[1].size_mm: -5 must be greater than 0" in message
    assert "markers[2].center_mm: 'middle' is not a pair of numbers" in message


def test_unknown_dictionary_lists_the_known_ones(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "7x7_9999", "markers": []})
    assert "unknown marker dictionary '7x7_9999'" in message and "apriltag_36h11" in message


def test_overlapping_markers_are_refused(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250", "markers": [
        {"id": 1, "size_mm": 100, "center_mm": [0, 0]},
        {"id": 2, "size_mm": 100, "center_mm": [105, 0]},  # touches quiet zones
    ]})
    assert "markers[1]: marker 2 overlaps marker 1" in message


def test_marker_overlapping_the_ring_is_refused(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250",
                                     "rings": [{"radius_mm": 300, "width_mm": 20}],
                                     "markers": [{"id": 1, "size_mm": 100, "center_mm": [280, 0]}]})
    assert "marker 1 overlaps the ring (rings[0])" in message


def test_marker_too_small_to_print(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250",
                                     "markers": [{"id": 1, "size_mm": 6, "center_mm": [0, 0]}]})
    assert "markers[0].size_mm: 6 mm is too small to print" in message


def test_duplicate_ids_are_refused(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250", "markers": [
        {"id": 1, "size_mm": 50, "center_mm": [0, 0]},
        {"id": 1, "size_mm": 50, "center_mm": [200, 0]}]})
    assert "markers[1].id: 1 is used twice (also markers[0])" in message


def test_nesting_needs_an_outer_marker_with_black_centre(tmp_path):
    assert 246 in centre_black_ids("DICT_6X6_250") and 1 not in centre_black_ids("DICT_6X6_250")
    message = problems_of(tmp_path, {"dictionary": "6x6_250", "markers": [
        {"id": 1, "size_mm": 120, "center_mm": [0, 0]},
        {"id": 164, "size_mm": 29, "center_mm": [0, 0], "nested_in": 1, "quiet_zone_mm": 2}]})
    assert "markers[0].id: marker 1 cannot hold a nested marker" in message and "246" in message


def test_nested_marker_must_fit_the_central_cells(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250", "markers": [
        {"id": 246, "size_mm": 120, "center_mm": [0, 0]},
        {"id": 164, "size_mm": 40, "center_mm": [0, 0], "nested_in": 246}]})
    assert "marker 164 with its quiet zone must fit in the central 2x2 cells of marker 246" in message


def test_extent_too_small(tmp_path):
    message = problems_of(tmp_path, {"dictionary": "6x6_250", "extent_mm": [100, 100],
                                     "markers": [{"id": 1, "size_mm": 100, "center_mm": [0, 0]}]})
    assert "extent_mm: [100.0, 100.0] mm does not hold everything" in message


def test_missing_file():
    with pytest.raises(InputError, match="nope.yaml: no such file"):
        load_pad_file("nope.yaml")


def test_cue_must_sit_in_one_band(tmp_path):
    message = problems_of(tmp_path, {"nested_squares": [
        {"sizes_mm": [400, 200, 100], "cue": {"center_mm": [100, 100], "size_mm": 60}}]})
    assert "nested_squares[0].cue" in message and "wholly inside one band" in message


def test_tolerance_mm_for_the_pad_and_per_marker_round_trips(tmp_path):
    """The pad as built (docs/pads.md): pad-wide and per marker, read into metres and written
    back as given."""
    pad = load_pad_file(write(tmp_path, {
        "dictionary": "6x6_250", "tolerance_mm": 0.8,
        "markers": [{"id": 1, "size_mm": 100, "center_mm": [0, 0], "tolerance_mm": 1.5},
                    {"id": 2, "size_mm": 100, "center_mm": [200, 0]}]}))
    assert pad.tolerance_m == pytest.approx(0.0008)
    assert pad.marker(1).tolerance_m == pytest.approx(0.0015) and pad.marker(2).tolerance_m is None
    again = pad_from_dict(yaml.safe_load(dump_pad(pad)))
    assert again.tolerance_m == pad.tolerance_m and again.markers == pad.markers
    assert resolve_pad("aruco-8").tolerance_m is None  # states none: the default applies


@pytest.mark.parametrize("value, message", [
    (-1, "tolerance_mm: -1 must be at least 0"),
    (".nan", "tolerance_mm: nan is not a finite number"),
    ("'one'", "tolerance_mm: 'one' is not a number"),
    (80, "tolerance_mm: 80 is more than 50 mm"),
])
def test_a_bad_tolerance_names_the_field_and_the_value(tmp_path, value, message):
    text = ("dictionary: 6x6_250\n"
            f"markers:\n  - {{id: 1, size_mm: 100, center_mm: [0, 0], tolerance_mm: {value}}}\n")
    assert f"markers[0].{message}" in problems_of(tmp_path, text)
    assert message in problems_of(tmp_path, f"tolerance_mm: {value}\n" + text.replace(
        f", tolerance_mm: {value}", ""))


MARKER = {"id": 1, "size_mm": 100, "center_mm": [0, 0]}
SQUARES = {"center_mm": [0, 0], "sizes_mm": [200, 120, 60],
           "cue": {"center_mm": [80, 0], "size_mm": 10}}


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300])
@pytest.mark.parametrize("where, pad, field", [
    ("center x", lambda v: {"markers": [{**MARKER, "center_mm": [v, 0]}]}, "markers[0].center_mm"),
    ("center y", lambda v: {"markers": [{**MARKER, "center_mm": [0, v]}]}, "markers[0].center_mm"),
    ("size", lambda v: {"markers": [{**MARKER, "size_mm": v}]}, "markers[0].size_mm"),
    ("rotation", lambda v: {"markers": [{**MARKER, "rotation_deg": v}]}, "markers[0].rotation_deg"),
    ("quiet zone", lambda v: {"markers": [{**MARKER, "quiet_zone_mm": v}]},
     "markers[0].quiet_zone_mm"),
    ("extent", lambda v: {"markers": [MARKER], "extent_mm": [300, v]}, "extent_mm"),
    ("ring centre", lambda v: {"markers": [MARKER], "rings": [
        {"center_mm": [v, 0], "radius_mm": 400, "width_mm": 20}]}, "rings[0].center_mm"),
    ("ring radius", lambda v: {"markers": [MARKER], "rings": [
        {"radius_mm": v, "width_mm": 20}]}, "rings[0].radius_mm"),
    ("ring width", lambda v: {"markers": [MARKER], "rings": [
        {"radius_mm": 400, "width_mm": v}]}, "rings[0].width_mm"),
    ("squares centre", lambda v: {"nested_squares": [{**SQUARES, "center_mm": [0, v]}]},
     "nested_squares[0].center_mm"),
    ("squares size", lambda v: {"nested_squares": [{**SQUARES, "sizes_mm": [v, 120, 60]}]},
     "nested_squares[0].sizes_mm[0]"),
    ("squares rotation", lambda v: {"nested_squares": [{**SQUARES, "rotation_deg": v}]},
     "nested_squares[0].rotation_deg"),
    ("cue centre", lambda v: {"nested_squares": [{**SQUARES, "cue": {"center_mm": [v, 0],
                                                                       "size_mm": 10}}]},
     "nested_squares[0].cue.center_mm"),
    ("cue size", lambda v: {"nested_squares": [{**SQUARES, "cue": {"center_mm": [80, 0],
                                                                     "size_mm": v}}]},
     "nested_squares[0].cue.size_mm"),
])
def test_non_finite_and_absurd_numbers_are_refused_with_the_field_named(tmp_path, where, pad,
                                                                         field, bad):
    data = {"vl_pad": 1, "name": "bad", "dictionary": "6x6_250", **pad(bad)}
    message = problems_of(tmp_path, data)
    assert f"pad.yaml: {field}: " in message and "problems" not in message, message
    if math.isfinite(bad):
        assert "beyond 100000" in message, message
    else:
        assert f"{bad!r} is not a finite number" in message, message


def test_a_pad_of_100_m_is_still_read(tmp_path):
    pad = load_pad_file(write(tmp_path, {"vl_pad": 1, "dictionary": "6x6_250", "markers": [
        {**MARKER, "size_mm": 100_000}]}))
    assert pad.markers[0].size_m == 100.0


def test_a_survey_section_is_read_past_and_must_be_a_mapping(tmp_path):
    """vl survey-pad's record (docs/survey-pad.md): the loader takes it, vl reads nothing from it."""
    data = {"name": "p", "dictionary": "6x6_250",
            "markers": [{"id": 1, "size_mm": 100, "center_mm": [0, 0]}],
            "survey": {"gauge": "centroid", "markers": [{"id": 1, "displacement_mm": [0.1, 0]}]}}
    assert load_pad_file(write(tmp_path, data)).marker(1).center_m == (0.0, 0.0)
    data["survey"] = [1, 2]
    with pytest.raises(InputError, match=r"survey: must be a mapping \(as vl survey-pad writes"):
        load_pad_file(write(tmp_path, data))
