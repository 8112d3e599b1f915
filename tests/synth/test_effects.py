"""Each effect does what it says, measured on images made for it."""

import math

import numpy as np
import pytest

from vlcli.synth import effects as fx


def step_image(h=64, w=96, dark=40.0, light=200.0, vertical=True):
    """Dark left half, light right half (edge between columns w/2-1 and w/2)."""
    image = np.full((h, w), dark, np.float32)
    if vertical:
        image[:, w // 2:] = light
    else:
        image[h // 2:, :] = light
    return image


def width_10_90(profile: np.ndarray, dark: float, light: float) -> float:
    """Distance between the 10% and 90% crossings of a rising edge profile (linear interp)."""
    p = (profile - dark) / (light - dark)
    x = np.arange(len(p), dtype=float)

    def crossing(level):
        i = int(np.argmax(p >= level))
        return x[i - 1] + (level - p[i - 1]) / (p[i] - p[i - 1])

    return crossing(0.9) - crossing(0.1)


def test_noise_sigma_and_shot_noise_are_what_was_asked():
    rng = np.random.default_rng(0)
    flat = np.full((400, 400), 100.0, np.float32)
    read = fx.add_noise(flat, rng, sigma=3.0)
    assert read.std() == pytest.approx(3.0, rel=0.02)
    assert read.mean() == pytest.approx(100.0, abs=0.05)
    both = fx.add_noise(flat, rng, sigma=3.0, shot=0.1)  # variance 9 + 0.1 * 100 = 19
    assert both.std() == pytest.approx(math.sqrt(19.0), rel=0.02)
    bright = fx.add_noise(np.full((400, 400), 225.0, np.float32), rng, sigma=0.0, shot=0.1)
    assert bright.std() == pytest.approx(math.sqrt(22.5), rel=0.02)


def test_noise_is_reproducible_by_seed_and_differs_between_seeds():
    flat = np.full((50, 50), 120.0, np.float32)
    a = fx.add_noise(flat, np.random.default_rng(7), 2.0)
    b = fx.add_noise(flat, np.random.default_rng(7), 2.0)
    c = fx.add_noise(flat, np.random.default_rng(8), 2.0)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_gaussian_blur_widens_an_edge_by_2_56_sigma():
    edge = step_image()
    for sigma in (1.0, 2.5):
        row = fx.gaussian_blur(edge, sigma)[32]
        assert width_10_90(row, 40, 200) == pytest.approx(2.5631 * sigma, rel=0.05)


def test_defocus_spreads_an_edge_over_the_disc():
    edge = step_image()
    for radius in (2.0, 4.0):
        row = fx.defocus(edge, radius)[32]
        # Edge spread of a uniform disc: the share of its area left of x; 10%..90% is
        # +-0.6870 r, whatever the radius.
        assert width_10_90(row, 40, 200) == pytest.approx(2 * 0.6870 * radius, abs=0.25)
        assert row[: 48 - int(radius) - 1].max() == pytest.approx(40, abs=1e-3)  # no wider
    kernel = fx.disc_kernel(3.0)
    assert kernel.sum() == pytest.approx(1.0)


def test_motion_blur_smears_along_its_direction_only():
    vertical_edge = step_image()
    smeared = fx.motion_blur(vertical_edge, 8.0, 0.0)[32]  # horizontal streak
    assert width_10_90(smeared, 40, 200) == pytest.approx(0.8 * 8.0, abs=0.3)
    across = fx.motion_blur(vertical_edge, 8.0, 90.0)[32]  # streak along the edge
    assert np.allclose(across, vertical_edge[32], atol=1e-3)
    diagonal = fx.line_kernel(10.0, 30.0)
    ys, xs = np.mgrid[: diagonal.shape[0], : diagonal.shape[1]]
    c = diagonal.shape[0] // 2
    assert (diagonal * (xs - c)).sum() == pytest.approx(0.0, abs=1e-5)  # centred
    angle = math.degrees(math.atan2((diagonal * (ys - c) * (xs - c)).sum(),
                                    (diagonal * (xs - c) ** 2).sum()))
    assert angle == pytest.approx(30.0, abs=1.0)


def test_vignetting_darkens_the_corners_by_the_strength():
    flat = np.full((60, 80), 200.0, np.float32)
    out = fx.vignette(flat, 0.3)
    assert out[0, 0] == pytest.approx(140.0, rel=1e-3)
    assert out[59, 79] == pytest.approx(140.0, rel=1e-3)
    assert out[29:31, 39:41].min() > 199.9
    assert out[0, 40] > out[0, 0]
    off_centre = fx.vignette(flat, 0.3, center_px=(10.0, 10.0))
    assert off_centre[10, 10] == pytest.approx(200.0) and off_centre[59, 79] == pytest.approx(140.0)


def test_exposure_and_gamma():
    ramp = np.linspace(0, 200, 11, dtype=np.float32).reshape(1, -1)
    assert np.allclose(fx.expose(ramp, 2.0), np.minimum(ramp * 2, 255))
    assert fx.expose(ramp, 2.0).max() == 255
    mid = fx.apply_gamma(np.full((1, 1), 127.5, np.float32), 2.2)
    assert mid[0, 0] == pytest.approx(255 * 0.5 ** (1 / 2.2), rel=1e-5)
    assert np.array_equal(fx.apply_gamma(ramp, 1.0), ramp)


def test_occluders_hide_what_they_cover():
    image = np.full((60, 80), 250.0, np.float32)
    square = np.array([[20.0, 10.0], [40.0, 10.0], [40.0, 30.0], [20.0, 30.0]])
    out = fx.occlude(image, [square], level=30.0)
    assert np.all(out[12:29, 22:39] == pytest.approx(30.0))
    assert np.all(out[40:, :] == 250.0) and np.all(out[:, 50:] == 250.0)
    edge = out[20, 20]  # the occluder's left edge runs through this column's centre
    assert 30 < edge < 250
    mask = fx.occluded_mask((60, 80), [square])
    assert mask[20, 30] and not mask[50, 70]


def test_random_occluders_are_seeded_blobs_in_the_image():
    a = fx.random_occluders(np.random.default_rng(1), 320, 240, 3, 50.0)
    b = fx.random_occluders(np.random.default_rng(1), 320, 240, 3, 50.0)
    c = fx.random_occluders(np.random.default_rng(2), 320, 240, 3, 50.0)
    assert len(a) == 3 and all(np.array_equal(p, q) for p, q in zip(a, b))
    assert not np.allclose(a[0].mean(axis=0), c[0].mean(axis=0))
    for blob in a:
        span = blob.max(axis=0) - blob.min(axis=0)
        assert span.max() <= 50.0 and span.min() > 10


def test_quantize_rounds_and_clips():
    out = fx.quantize(np.array([[-3.0, 0.4, 0.6, 254.5, 300.0]]))
    assert out.dtype == np.uint8 and out.tolist() == [[0, 0, 1, 254, 255]]


def test_effects_none_changes_nothing_but_quantisation():
    image = np.random.default_rng(0).uniform(0, 255, (30, 40)).astype(np.float32)
    assert np.array_equal(fx.Effects.none().apply(image), fx.quantize(image))


def test_random_effects_need_a_generator():
    with pytest.raises(ValueError, match="rng"):
        fx.Effects().apply(np.zeros((10, 10), np.float32))


def test_low_light_keeps_the_brightness_and_grows_the_noise_as_the_sensor_does():
    flat = np.full((400, 400), 100.0, np.float32)
    sigma, shot = 1.5, 0.02
    for light in (1.0, 0.1, 0.02):
        out = fx.low_light(flat, np.random.default_rng(3), light, 1.0, sigma, shot)
        want = math.sqrt(sigma ** 2 / light ** 2 + shot * 100.0 / light)
        assert out.mean() == pytest.approx(100.0, abs=4 * want / 400)
        assert out.std() == pytest.approx(want, rel=0.02)


def test_low_light_through_effects_apply_is_noisier_at_the_same_brightness():
    flat = np.full((300, 300), 120.0, np.float32)
    day = fx.Effects.none().with_(noise_sigma=1.5, shot_noise=0.02)
    dusk = day.with_(light_level=0.05)
    a = day.apply(flat, np.random.default_rng(1)).astype(float)
    b = dusk.apply(flat, np.random.default_rng(1)).astype(float)
    assert abs(a.mean() - b.mean()) < 0.5
    assert b.std() > 10 * a.std()


def test_auto_exposure_steps_a_third_of_a_stop_a_frame_toward_its_target():
    ae = fx.AutoExposure(target_level=110.0, step_ev=1 / 3)
    scene = np.full((10, 10), 220.0)  # a stop too bright
    gains = [ae.meter(np.minimum(scene * ae.exposure, 255)) for _ in range(5)]
    np.testing.assert_allclose(gains[:3], [2 ** (-1 / 3), 2 ** (-2 / 3), 0.5], rtol=1e-12)
    assert gains[3] == gains[4] == pytest.approx(0.5)  # within half a step: it stays
    # The image after a step is the scene times exactly the new exposure.
    flat = np.full((20, 20), 90.0, np.float32)
    out = fx.Effects.none().with_(exposure=gains[0]).apply(flat)
    assert np.all(out == np.rint(90.0 * 2 ** (-1 / 3)))


def test_noise_is_its_formula_bit_for_bit_and_leaves_the_image_alone():
    image = np.random.default_rng(1).uniform(-5, 260, (90, 70)).astype(np.float32)
    kept = image.copy()
    for sigma, shot in ((1.5, 0.02), (0.0, 0.1), (3.0, 0.0)):
        got = fx.add_noise(image, np.random.default_rng(9), sigma, shot)
        var = np.float32(sigma * sigma) + np.float32(shot) * np.maximum(image, 0)
        normal = np.random.default_rng(9).standard_normal(image.shape, dtype=np.float32)
        assert got.dtype == np.float32
        assert got.tobytes() == (image + np.sqrt(var) * normal).tobytes()
    assert np.array_equal(image, kept)
