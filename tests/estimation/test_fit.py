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


def test_the_other_branch_is_evaluated_only_when_kept_and_then_as_refine_lm_gives_it(
        pad, camera, monkeypatch):
    """solve refines IPPE's other branch to its pose only and finishes it (projections,
    Jacobian, RMS) only when it ends in a minimum of its own: that finished candidate is bit
    for bit what refine_lm gives in one go, and one ending in the same minimum is dropped."""
    from vlcli.estimation import refine

    kept_any = dropped_any = False
    # one marker at 1 m: both branches end in one minimum; at 4 m: in two
    for height_m in (1.0, 4.0):
        pose = look_down_pose(0.1, 0.05, height_m, yaw_deg=20.0, tilt_x_deg=10.0)
        rng = np.random.default_rng(3)
        m = pad.markers[0]
        px = project(m.corners_pad_m(), camera, pose)
        det = Detection(m.id, px + rng.normal(0, 0.3, px.shape), m.corners_pad_m(), m.size_m)
        points, corners = refine.stack([det])
        for start in refine.ippe_candidates(camera, points, corners):
            whole = refine.refine_lm(camera, points, corners, start)
            part = refine.refine_lm(camera, points, corners, start, evaluate=False)
            assert part.projected_px is None and part.J is None and np.isnan(part.rms_px)
            done = refine.evaluated(camera, points, corners, part)
            for a, b in ((whole.rvec, done.rvec), (whole.tvec, done.tvec),
                         (whole.projected_px, done.projected_px), (whole.J, done.J),
                         (whole.pose.R_pad_cam, done.pose.R_pad_cam)):
                assert a.tobytes() == b.tobytes()
            assert whole.rms_px == done.rms_px
        got = []
        real = ambiguity.resolve
        monkeypatch.setattr(ambiguity, "resolve", lambda c, *a, **k: got.append(c) or real(
            c, *a, **k))
        assert fit.solve(camera, [det]) is not None
        monkeypatch.setattr(ambiguity, "resolve", real)
        for cand in got[0]:
            assert cand.projected_px is not None and np.isfinite(cand.rms_px)
        kept_any |= len(got[0]) == 2
        dropped_any |= len(got[0]) == 1
    assert kept_any and dropped_any
