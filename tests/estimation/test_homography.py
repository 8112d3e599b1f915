"""The ground-to-image homography: exact on exact points, four of them included."""

from __future__ import annotations

import numpy as np
import pytest

from vlcli.estimation.homography import ground_to_image_homography, homography_jacobian


@pytest.mark.parametrize("n", [4, 5, 12])
def test_the_homography_maps_exact_points_exactly(n):
    """Four points (one marker's corners) fix the homography as well as many do."""
    rng = np.random.default_rng(n)
    H = np.array([[800.0, 40.0, 640.0], [-30.0, 790.0, 360.0], [0.05, -0.08, 1.0]])
    world = rng.uniform(-0.3, 0.3, (n, 2))
    image, _ = homography_jacobian(H, world)
    fitted = ground_to_image_homography(world, image)
    np.testing.assert_allclose(fitted, H, rtol=1e-7, atol=1e-9)
