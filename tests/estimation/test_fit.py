"""fit.solve when the ambiguity goes to a branch it had not refined."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from vlcli.estimation import ambiguity, fit
from vlcli.geometry import look_down_pose
from vlcli.synth.render import project
from vlcli.types import Detection


def test_a_chosen_branch_left_unrefined_is_refined_before_its_covariance(pad, camera, monkeypatch):
    """A branch IPPE already fits hopelessly is kept unrefined; should the references still
    choose it (an attitude far off, as from a frozen camera), solve refines it first instead of
    failing on its missing projections."""
    pose = look_down_pose(0.3, -0.2, 2.0, yaw_deg=10.0, tilt_x_deg=25.0)
    rng = np.random.default_rng(0)
    dets = []
    for m in pad.markers:
        px = project(m.corners_pad_m(), camera, pose)
        dets.append(Detection(m.id, px + rng.normal(0, 0.2, px.shape), m.corners_pad_m(),
                              m.size_m))
    real = ambiguity.resolve
    chosen = []

    def choose_the_other(candidates, *args, **kwargs):
        choice = real(candidates, *args, **kwargs)
        assert choice.other is not None and choice.other.projected_px is None  # left unrefined
        chosen.append(choice.other)
        return replace(choice, best=choice.other, other=choice.best)

    monkeypatch.setattr(ambiguity, "resolve", choose_the_other)
    result = fit.solve(camera, dets)
    assert chosen
    assert result is not None and np.all(np.isfinite(result.covariance))
    assert result.residuals_px.shape == (4 * len(dets), 2)
    # so hopeless a branch, once refined, falls into the one minimum there is
    assert np.linalg.norm(result.pose.t_pad_cam_m - pose.t_pad_cam_m) < 0.01
