"""Sub-pixel corner refinement against quadrilaterals drawn with known corners.

From starts up to 1 px off, the refined corners are measured within ~0.17 px (0.2 allowed);
part of that is the drawing's own 1/16-px rasterisation.
"""

from __future__ import annotations

import numpy as np
import pytest

from vlcli.detection.edges import refine_quads

SUPER = 8  # drawn at 8x and averaged down: anti-aliased edges, exact corners
TOL_PX = 0.2


def _draw(corners_px: np.ndarray, dark_inside: bool, blur_px: float = 0.0) -> np.ndarray:
    import cv2

    h, w = 120, 160
    fine = np.full((h * SUPER, w * SUPER), 0 if not dark_inside else 220, np.uint8)
    # pixel centres at whole numbers: fine pixel j covers [j/S - 1/2, (j+1)/S - 1/2)
    pts = np.round(((corners_px + 0.5) * SUPER - 0.5) * 16).astype(np.int32)
    cv2.fillPoly(fine, [pts], 30 if dark_inside else 230, cv2.LINE_8, 4)
    image = fine.reshape(h, SUPER, w, SUPER).mean(axis=(1, 3)).astype(np.float32)
    if blur_px:
        image = cv2.GaussianBlur(image, (0, 0), blur_px)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


QUAD = np.array([[40.3, 30.7], [111.2, 38.1], [104.6, 95.4], [35.9, 88.2]])  # clockwise


@pytest.mark.parametrize("dark_inside", [True, False])
@pytest.mark.parametrize("blur_px", [0.0, 1.0])
def test_refines_perturbed_corners(dark_inside, blur_px):
    image = _draw(QUAD, dark_inside, blur_px)
    start = QUAD + np.random.default_rng(1).uniform(-1.0, 1.0, QUAD.shape)
    out = refine_quads(image, start[None], np.array([dark_inside]), np.array([3.0]))[0]
    assert np.abs(start - QUAD).max() > 0.5  # the start is really off
    assert np.abs(out - QUAD).max() < TOL_PX


def test_wrong_polarity_is_not_refined():
    """Asked for a dark square where there is a light one, no edge of that kind is found."""
    image = _draw(QUAD, dark_inside=False)
    start = QUAD + 0.7
    out = refine_quads(image, start[None], np.array([True]), np.array([3.0]))[0]
    np.testing.assert_array_equal(out, start)


def test_several_quadrilaterals_at_once():
    image = _draw(QUAD, True)
    other = np.array([[5.0, 5.0], [20.0, 5.0], [20.0, 20.0], [5.0, 20.0]])  # plain white there
    out = refine_quads(image, np.stack([QUAD + 0.6, other]), np.array([True, True]),
                       np.array([3.0, 3.0]))
    assert np.abs(out[0] - QUAD).max() < TOL_PX
    np.testing.assert_array_equal(out[1], other)  # nothing to refine against: kept


def test_no_quadrilaterals():
    assert refine_quads(np.zeros((10, 10), np.uint8), np.zeros((0, 4, 2)), np.zeros(0, bool),
                        np.zeros(0)).shape == (0, 4, 2)


@pytest.mark.parametrize("camera", [None, "distorted"])
def test_the_corner_sigma_follows_the_noise(camera):
    """The refinement's own corner sigma (its edge fits' scatter carried into the corners)
    grows with the image's noise as the corners' real error does: within 0.6-1.6x of the RMS
    error over 60 noisy draws at noise 10 and 30 (where noise, not the drawing, dominates),
    and about 3x from one to the other."""
    from vlcli.camera import CameraModel
    from vlcli.detection.edges import refine_quads_sigma

    lens = None if camera is None else CameraModel(160, 120, 150.0, 150.0, 80.0, 60.0,
                                                   (0.01, 0.0, 0.0, 0.0, 0.0))
    base = _draw(QUAD, True, 1.0).astype(np.float32)
    rng = np.random.default_rng(5)
    measured = {}
    for sigma in (10.0, 30.0):
        errors, sigmas = [], []
        for _ in range(60):
            image = np.clip(np.rint(base + rng.normal(0, sigma, base.shape)), 0, 255)
            start = QUAD + rng.uniform(-0.5, 0.5, QUAD.shape)
            out, s = refine_quads_sigma(image.astype(np.uint8), start[None], np.array([True]),
                                        np.array([3.0]), lens)
            errors.append(out[0] - QUAD)
            sigmas.append(s[0])
        actual = float(np.sqrt(np.mean(np.square(errors))))
        measured[sigma] = float(np.sqrt(np.mean(np.square(sigmas))))
        assert 0.6 < measured[sigma] / actual < 1.6, (sigma, measured[sigma], actual)
    assert 2.0 < measured[30.0] / measured[10.0] < 4.0


def test_an_unrefined_quadrilateral_has_no_sigma():
    from vlcli.detection.edges import refine_quads_sigma

    out, s = refine_quads_sigma(np.full((120, 160), 128, np.uint8), QUAD[None],
                                np.array([True]), np.array([3.0]))
    assert np.array_equal(out[0], QUAD) and np.isnan(s[0])



@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf - inf: no edge
def test_a_nan_reach_keeps_its_corners_and_the_others_are_refined():
    from vlcli.detection.edges import refine_quads_sigma

    image = _draw(QUAD, True)
    start = np.stack([QUAD + 0.6, QUAD + 0.6])
    out, s = refine_quads_sigma(image, start, np.array([True, True]), np.array([np.nan, 3.0]))
    np.testing.assert_array_equal(out[0], start[0])
    assert np.isnan(s[0])
    assert np.abs(out[1] - QUAD).max() < TOL_PX and np.isfinite(s[1])


@pytest.mark.parametrize("dark_inside", [True, False])
def test_the_window_changes_with_the_reach_only_at_quarter_pixels(dark_inside):
    """The samples lie every half pixel, the steps between them: a reach within one quarter
    pixel gives the same corners, the next quarter other ones."""
    image = _draw(QUAD, dark_inside, 1.0)
    start = QUAD + np.random.default_rng(3).uniform(-1.0, 1.0, QUAD.shape)

    def refined(reach):
        return refine_quads(image, start[None], np.array([dark_inside]), np.array([reach]))[0]

    np.testing.assert_array_equal(refined(1.5), refined(1.74))
    np.testing.assert_array_equal(refined(1.25), refined(1.3))
    assert not np.array_equal(refined(1.5), refined(1.75))


BIG = np.array([[60.3, 40.7], [262.2, 52.1], [251.6, 214.4], [48.9, 201.2]])  # clockwise


def _draw_big(noise_sigma: float, seed: int) -> np.ndarray:
    import cv2

    h, w = 260, 320
    fine = np.full((h * SUPER, w * SUPER), 200, np.uint8)
    pts = np.round(((BIG + 0.5) * SUPER - 0.5) * 16).astype(np.int32)
    cv2.fillPoly(fine, [pts], 30, cv2.LINE_8, 4)
    image = cv2.GaussianBlur(fine.reshape(h, SUPER, w, SUPER).mean(axis=(1, 3)).astype(
        np.float32), (0, 0), 1.0)
    image += np.random.default_rng(seed).normal(0.0, noise_sigma, image.shape)
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_corner_far_out_in_a_noisy_frame_is_found_again(seed):
    """At dusk OpenCV's outline can put a corner 10-36 px out in the background (noise merged
    with the marker in its threshold; docs/performance.md). The two edges through it are
    then nowhere near the window either side of them, and the noise there once passed for
    edge points (every step over 8 grey levels counted): the corner stayed ~25 px off. Now
    the edges are looked for over the reach (most of a cell) and the corners refined from
    there: within 2 px at noise 30 (contrast 170), as the other corners."""
    from vlcli.detection.edges import refine_quads_sigma

    image = _draw_big(30.0, seed)
    start = BIG.copy()
    start[2] += [18.0, 16.0]  # 24 px out along the diagonal
    out, sigma = refine_quads_sigma(image, start[None], np.array([True]), np.array([22.0]))
    err = np.hypot(*(out[0] - BIG).T)
    assert err.max() < 2.0, err
    assert np.isfinite(sigma[0])


def test_an_outline_beyond_the_window_is_refined_from_where_the_edges_went():
    """A start 4 px off (beyond the 3 px window either side of an edge): the first pass's
    edge points are cut by the window's end, so the corners are refined once more from where
    they went, and land within the clean drawing's tolerance."""
    image = _draw_big(0.0, 0)
    start = BIG + np.array([[-4.0, -3.0], [4.0, -3.0], [3.0, 4.0], [-4.0, 3.0]])
    out = refine_quads(image, start[None], np.array([True]), np.array([22.0]))[0]
    assert np.abs(out - BIG).max() < TOL_PX
