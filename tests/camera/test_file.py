"""Camera files: ROS camera_info and OpenCV FileStorage, presets, errors."""

import dataclasses

import numpy as np
import pytest
import yaml

from vlcli.camera import CameraModel
from vlcli.camera.file import fov_deg, load_camera, presets, save_camera
from vlcli.errors import InputError

ROS_FISHEYE = """
image_width: 640
image_height: 480
camera_name: fish
camera_matrix: {rows: 3, cols: 3, data: [300.0, 0, 320.5, 0, 301.0, 240.25, 0, 0, 1]}
distortion_model: equidistant
distortion_coefficients: {rows: 1, cols: 4, data: [0.1, -0.02, 0.003, -0.0004]}
rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}
projection_matrix: {rows: 3, cols: 4, data: [300.0, 0, 320.5, 0, 0, 301.0, 240.25, 0, 0, 0, 1, 0]}
"""


def test_seed_002_preset_has_the_papers_values():
    cam = load_camera("seed-002")
    assert (cam.width_px, cam.height_px) == (1280, 720)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (912.5796, 909.4341, 669.2593, 322.0985)
    assert cam.distortion == (0.0486, -0.0907, 0.0003, -0.0009, 0.0)
    assert set(presets()) >= {"seed-002", "generic-720p"}


def test_generic_preset_is_90_degrees_diagonal():
    cam = load_camera("generic-720p")
    half_diag = np.hypot(cam.width_px, cam.height_px) / 2
    assert np.degrees(2 * np.arctan(half_diag / cam.fx)) == pytest.approx(90, abs=0.01)
    assert fov_deg(cam)[0] > fov_deg(cam)[1]


def test_ros_fisheye_reads(tmp_path):
    path = tmp_path / "fish.yaml"
    path.write_text(ROS_FISHEYE)
    cam = load_camera(path)
    assert cam.model == "fisheye" and cam.D.shape == (4,)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (300.0, 301.0, 320.5, 240.25)


@pytest.mark.parametrize("fmt", ["ros", "opencv"])
@pytest.mark.parametrize("model, dist", [("pinhole", (0.1, -0.2, 0.001, 0.002, 0.03)),
                                         ("pinhole", tuple(np.linspace(-0.1, 0.1, 8))),
                                         ("fisheye", (0.1, -0.02, 0.003, -0.0004))])
def test_round_trip(tmp_path, fmt, model, dist):
    cam = CameraModel(1920, 1080, 1400.5, 1399.25, 960.1, 540.2, tuple(float(d) for d in dist),
                      model, "cam", {"rms_px": 0.21, "views": 25})
    path = tmp_path / f"cam-{fmt}.yaml"
    save_camera(cam, path, fmt)
    again = load_camera(path)
    assert again == cam
    if fmt == "ros":
        assert again.metadata == {"rms_px": 0.21, "views": 25}
        assert yaml.safe_load(path.read_text())["distortion_model"] == cam.ros_distortion_model


def test_opencv_xml(tmp_path):
    import cv2

    path = tmp_path / "cam.xml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 800)
    fs.write("image_height", 600)
    fs.write("camera_matrix", np.array([[500.0, 0, 400], [0, 500, 300], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[0.01, 0.02, 0, 0, 0]]))
    fs.release()
    cam = load_camera(path)
    assert (cam.width_px, cam.fx, cam.cy) == (800, 500.0, 300.0)
    assert cam.distortion[:2] == (0.01, 0.02)


def test_project_and_undistort_are_inverse():
    cam = load_camera("seed-002")
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 50), rng.uniform(-0.3, 0.3, 50), np.ones(50)])
    px = cam.project(pts)
    assert np.allclose(cam.undistort_points(px), pts[:, :2], atol=1e-7)


def test_a_camera_changed_projects_with_its_own_lens_not_the_cached_one():
    """OpenCV's arrays are built once per camera model (CameraModel.cv_arrays): a model
    changed (scaled, replaced, another lens) between frames uses its own, bit for bit what
    OpenCV gives with fresh K and D; K and D stay fresh arrays."""
    import cv2

    cam = load_camera("seed-002")
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 20), rng.uniform(-0.3, 0.3, 20), np.ones(20)])
    cam.project(pts), cam.undistort_points(np.array([[10.0, 20.0]]))  # the first one's cache
    for other in (cam.scaled(1920, 1080), dataclasses.replace(cam, fx=700.0),
                  dataclasses.replace(cam, distortion=(-0.3, 0.1, 0.0, 0.0, 0.0)),
                  dataclasses.replace(cam, model="fisheye", distortion=(0.1, 0.0, 0.0, 0.0))):
        for c in (other, cam):
            zero = np.zeros(3)
            if c.model == "fisheye":
                want, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), zero, zero, c.K, c.D)
            else:
                want, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), zero, zero, c.K, c.D)
            assert np.array_equal(c.project(pts), want.reshape(-1, 2))
            assert np.allclose(c.undistort_points(c.project(pts)), pts[:, :2], atol=1e-7)
        assert not np.array_equal(other.project(pts), cam.project(pts))
    K = cam.K
    K[0, 0] = 1.0  # a caller's own copy: the camera is unchanged
    assert cam.K[0, 0] == cam.fx and cam.cv_arrays[0][0, 0] == cam.fx
    with pytest.raises(ValueError):
        cam.cv_arrays[0][0, 0] = 1.0


@pytest.mark.parametrize("text, message", [
    ("image_width: 640\n", "camera_matrix: missing"),
    ("image_width: 0\nimage_height: 1\ncamera_matrix: [1,0,0,0,1,0,0,0,1]\n",
     "image_width: 0 is not a whole number of pixels from 1 to 100000"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: [1,2,3]\n", "camera_matrix: needs 9 numbers, got 3"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: [1,0,0,0,1,0,0,0,1]\n"
     "distortion_model: bogus\n", "distortion_model: 'bogus' is not supported"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: [1,0,0,0,1,0,0,0,1]\n"
     "distortion_coefficients: [1, 2, 3]\n", "3 coefficients is not an OpenCV distortion model"),
    ("{{{", "invalid YAML"),
])
def test_bad_camera_files(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match="bad.yaml") as info:
        load_camera(path)
    assert message in str(info.value)


def test_unknown_preset_lists_presets():
    with pytest.raises(InputError, match="seed-002"):
        load_camera("no-such-camera")


def test_unwritable_output_leaves_nothing(tmp_path):
    cam = load_camera("seed-002")
    with pytest.raises(InputError, match="cannot write"):
        save_camera(cam, tmp_path / "missing-dir" / "cam.yaml")
    assert not (tmp_path / "missing-dir").exists()
    save_camera(cam, tmp_path / "cam.yaml")
    assert [p.name for p in tmp_path.iterdir()] == ["cam.yaml"]  # no temporary file left


def test_written_file_gets_the_usual_permissions(tmp_path):
    import os

    umask = os.umask(0o022)
    try:
        save_camera(load_camera("seed-002"), tmp_path / "cam.yaml")
    finally:
        os.umask(umask)
    assert (tmp_path / "cam.yaml").stat().st_mode & 0o777 == 0o644


def write_opencv_sample(path):
    """A camera file as OpenCV's samples carry it: camera_matrix and distortion only."""
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", np.array([[657.47, 0, 319.5], [0, 657.47, 239.5], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[-0.418, 0.507, 0, 0, -0.578]]))
    fs.release()
    return path


def test_a_camera_file_without_an_image_size_is_accepted(tmp_path):
    from vlcli.camera import with_image_size

    cam = load_camera(write_opencv_sample(tmp_path / "sample.yml"))
    assert not cam.size_known and cam.size is None
    assert (cam.fx, cam.cx, cam.cy) == (657.47, 319.5, 239.5)
    sized, note = with_image_size(cam, (640, 480), "first.png", "sample.yml")
    assert sized.size == (640, 480) and sized.fx == cam.fx
    assert note == ("the camera file sample.yml gives no image size: taking 640x480 px from "
                    "first.png")
    assert with_image_size(sized, (1, 1), "x") == (sized, None)
    with pytest.raises(InputError, match="gives no image size, so it cannot be scaled"):
        cam.scaled(320, 240)


def test_a_ros_file_without_a_size_and_one_with_half_a_size(tmp_path):
    path = tmp_path / "ros.yaml"
    path.write_text("camera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")
    assert load_camera(path).size is None
    path.write_text("image_width: 640\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")
    with pytest.raises(InputError, match="image_height: missing \\(give both image_width and"):
        load_camera(path)


def test_a_folder_or_a_file_that_is_no_camera_file_is_one_clean_line(tmp_path):
    import cv2

    folder = tmp_path / "camera.yaml"
    folder.mkdir()
    picture = tmp_path / "photo.png"
    cv2.imwrite(str(picture), np.zeros((8, 8), np.uint8))
    broken = tmp_path / "broken.xml"
    broken.write_text('<?xml version="1.0"?><opencv_storage><camera_matrix>oops')
    for path, message in ((folder, "is a folder, not a camera file"),
                          (picture, "not a camera file (binary content)"),
                          (broken, "not a readable OpenCV FileStorage file")):
        with pytest.raises(InputError) as info:
            load_camera(path)
        text = str(info.value)
        assert text.startswith(f"{path}: {message}") and "\n" not in text, text


def test_the_calibration_error_a_camera_file_states(tmp_path):
    """vl's rms_px and projection_sigma_px (under vl, or vl_* in OpenCV files) and OpenCV's
    avg_reprojection_error are read for the gate's allowance, and survive a round trip."""
    import cv2

    path = tmp_path / "cam.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("camera_matrix", np.array([[450.0, 0, 320], [0, 450, 240], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.zeros((1, 5)))
    fs.write("avg_reprojection_error", 0.182)
    fs.write("vl_projection_sigma_px", 0.12)
    fs.release()
    cam = load_camera(path)
    assert cam.metadata["avg_reprojection_error"] == pytest.approx(0.182)
    assert cam.metadata["projection_sigma_px"] == pytest.approx(0.12)
    for fmt in ("ros", "opencv"):
        save_camera(cam, tmp_path / f"again-{fmt}.yaml", fmt)
        again = load_camera(tmp_path / f"again-{fmt}.yaml")
        assert again.metadata["projection_sigma_px"] == pytest.approx(0.12)
        assert again.metadata["avg_reprojection_error"] == pytest.approx(0.182)


@pytest.mark.parametrize("field, value", [("rms_px", ".nan"), ("projection_sigma_px", "-0.1"),
                                          ("rms_px", "1e9"), ("projection_sigma_px", "'x'")])
def test_a_bad_calibration_error_names_the_field(tmp_path, field, value):
    path = tmp_path / "bad.yaml"
    path.write_text("image_width: 640\nimage_height: 480\ncamera_matrix: [450,0,320,0,450,240,0,0,1]\n"
                    f"vl:\n  {field}: {value}\n")
    with pytest.raises(InputError) as info:
        load_camera(path)
    assert f"bad.yaml: vl.{field}: " in str(info.value)
    assert "is not a number of pixels from 0 to 50" in str(info.value)


def test_the_rolling_shutter_readout_a_camera_file_states(tmp_path):
    """vl.rolling_shutter_ms is read (the gate undoes or allows for the skew) and survives a
    round trip in either format."""
    path = tmp_path / "cam.yaml"
    path.write_text("image_width: 640\nimage_height: 480\n"
                    "camera_matrix: [450,0,320,0,450,240,0,0,1]\nvl:\n  rolling_shutter_ms: 18\n")
    cam = load_camera(path)
    assert cam.metadata["rolling_shutter_ms"] == 18.0
    for fmt in ("ros", "opencv"):
        save_camera(cam, tmp_path / f"again-{fmt}.yaml", fmt)
        assert load_camera(tmp_path / f"again-{fmt}.yaml").metadata["rolling_shutter_ms"] == 18.0


@pytest.mark.parametrize("value", [".nan", "-1", "1e4", ".inf", "'fast'", "true"])
def test_a_bad_rolling_shutter_readout_names_the_field(tmp_path, value):
    path = tmp_path / "bad.yaml"
    path.write_text("image_width: 640\nimage_height: 480\n"
                    "camera_matrix: [450,0,320,0,450,240,0,0,1]\n"
                    f"vl:\n  rolling_shutter_ms: {value}\n")
    with pytest.raises(InputError) as info:
        load_camera(path)
    assert "bad.yaml: vl.rolling_shutter_ms: " in str(info.value)
    assert "is not a readout time in milliseconds from 0 to 500" in str(info.value)


def test_a_bad_rolling_shutter_readout_is_one_error_line(tmp_path):
    from typer.testing import CliRunner

    from vlcli.cli import app

    path = tmp_path / "bad.yaml"
    path.write_text("image_width: 640\nimage_height: 480\n"
                    "camera_matrix: [450,0,320,0,450,240,0,0,1]\n"
                    "vl:\n  rolling_shutter_ms: -3\n")
    result = CliRunner().invoke(app, ["locate", str(tmp_path / "x.png"), "--pad", "aruco-8",
                                      "--camera", str(path)])
    assert result.exit_code == 2
    assert "error: " in result.output and "vl.rolling_shutter_ms: -3" in result.output
    assert "Traceback" not in result.output


def opencv_file(path, K_data="[500., 0., 320., 0., 500., 180., 0., 0., 1.]", rows=3, cols=3,
                plain=False):
    """An OpenCV FileStorage camera file as written by hand, its camera_matrix as given."""
    matrix = K_data if plain else (f"!!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n"
                                   f"   dt: d\n   data: {K_data}")
    path.write_text(f"%YAML:1.0\n---\nimage_width: 640\nimage_height: 360\n"
                    f"camera_matrix: {matrix}\n")
    return path


@pytest.mark.parametrize("kwargs, message", [
    (dict(K_data="[500., 0., 320., 0., 500., 180., 0., 0.]"),
     "camera_matrix: data has 8 numbers, rows x cols is 3 x 3 = 9"),
    (dict(rows=2), "camera_matrix: data has 9 numbers, rows x cols is 2 x 3 = 6"),
    (dict(plain=True), "camera_matrix: a plain list: write it as an !!opencv-matrix"),
    (dict(K_data="[500., 0., 320., 0., 500., 180., 0., 0., 0.]"),
     "camera_matrix: the last row must be [0, 0, 1], got [0, 0, 0]"),
    (dict(K_data="[500., 0., 320., 0., 500., 180., 0., 0., 2.]"),
     "camera_matrix: the last row must be [0, 0, 1], got [0, 0, 2]"),
    (dict(K_data="[500., 0., 320., 3., 500., 180., 0., 0., 1.]"),
     "camera_matrix: K[1][0] must be 0, got 3"),
    (dict(K_data="[500., 1.0e+6, 320., 0., 500., 180., 0., 0., 1.]"),
     "camera_matrix: skew K[0][1] = 1e+06 px: vl's camera model has none"),
    (dict(K_data="[500., 0., .nan, 0., 500., 180., 0., 0., 1.]"),
     "camera_matrix: [500, 0, nan, 0, 500, 180, 0, 0, 1] has a value that is not a finite"),
    (dict(K_data="[1.0e+300, 0., 320., 0., 500., 180., 0., 0., 1.]"),
     "camera_matrix: focal lengths must be positive and at most 1e+06 px"),
    (dict(K_data="[500., 0., 9000., 0., 500., 180., 0., 0., 1.]"),
     "camera_matrix: principal point (9000, 180) is outside the 640x360 image"),
])
def test_bad_opencv_camera_files_are_refused_with_the_field_named(tmp_path, kwargs, message):
    path = opencv_file(tmp_path / "cv.yaml", **kwargs)
    with pytest.raises(InputError) as info:
        load_camera(path)
    assert str(info.value).startswith(f"{path}: {message}"), str(info.value)


@pytest.mark.parametrize("matrix, message", [
    ("{rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180, 0, 0, 1, 7]}",
     "camera_matrix: rows x cols (3 x 3) does not match the 10 numbers of data"),
    ("{rows: 3, cols: 3, data: [500, 0, 320, 0, 500, 180, 0, 0, 0]}",
     "camera_matrix: the last row must be [0, 0, 1], got [0, 0, 0]"),
    ("{rows: 3, cols: 3, data: [500, 1.0e+6, 320, 0, 500, 180, 0, 0, 1]}", "skew"),
    ("{rows: 3, cols: 3, data: [500, 0, .inf, 0, 500, 180, 0, 0, 1]}", "not a finite number"),
])
def test_bad_ros_camera_matrices_are_refused_with_the_field_named(tmp_path, matrix, message):
    path = tmp_path / "ros.yaml"
    path.write_text(f"image_width: 640\nimage_height: 360\ncamera_matrix: {matrix}\n")
    with pytest.raises(InputError) as info:
        load_camera(path)
    assert message in str(info.value) and str(info.value).startswith(str(path))


def test_a_small_skew_and_every_preset_are_accepted(tmp_path):
    cam = load_camera(opencv_file(tmp_path / "cv.yaml",
                                  K_data="[500., 0.2, 320., 0., 500., 180., 0., 0., 1.]"))
    assert (cam.fx, cam.cx) == (500.0, 320.0)
    for name in presets():
        load_camera(name)
