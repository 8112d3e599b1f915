"""Pose estimators: where the camera is in the pad frame, from detected marker corners.

One module per estimator (``ippe``, ``lmve``, ``joint``, ``area``, ``planar``) plus the shared
pieces: :mod:`.fit` (one planar pose fit, shared by ``ippe``, ``lmve`` and ``joint``),
:mod:`.ambiguity` (the planar two-fold ambiguity), :mod:`.jacobian` (pixel Jacobians,
covariance, Cramer-Rao bound), :mod:`.refine` (IPPE candidates and Levenberg-Marquardt),
:mod:`.noise` (the corner-noise model) and :mod:`.attitude` (the autopilot's roll/pitch as a
gravity direction in the camera frame). See docs/estimators.md.
"""

from __future__ import annotations

from vlcli.errors import InputError


def require_camera(estimator: str, camera):
    """``camera``, or the input error of an estimator that cannot run without a camera file."""
    if camera is None:
        raise InputError(f"the {estimator} estimator needs a camera file (--camera); without "
                         "one use --estimator planar")
    return camera
