"""The corner-noise model: size prior and its pooling with the residuals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.estimation import noise


def test_side_is_the_square_root_of_the_area():
    square = np.array([[10.0, 10.0], [50.0, 10.0], [50.0, 50.0], [10.0, 50.0]])
    assert noise.side_px(square) == pytest.approx(40.0)
    assert noise.side_px(square[::-1]) == pytest.approx(40.0)  # either winding


def test_prior_falls_to_its_floor_as_markers_grow():
    small, mid, big = (noise.prior_sigma_px(s) for s in (15.0, 80.0, 600.0))
    assert small > 5 * mid and mid > big
    assert noise.FLOOR_PX < mid < 1.1 * noise.FLOOR_PX
    assert big == pytest.approx(noise.FLOOR_PX, rel=1e-3)


def test_residuals_pull_the_prior_by_their_degrees_of_freedom():
    prior = noise.prior_sigma_px(80.0)
    assert noise.corner_sigma_px(80.0, 0.0, 0.0) == pytest.approx(prior)
    # many residual dof at 1 px: the estimate goes to 1 px
    assert noise.corner_sigma_px(80.0, 1000.0, 1000.0) == pytest.approx(1.0, rel=0.01)
    # as many dof as the prior: halfway in variance
    half = math.sqrt((prior**2 + 1.0) / 2)
    assert noise.corner_sigma_px(80.0, noise.PRIOR_DOF, noise.PRIOR_DOF) == pytest.approx(half)
