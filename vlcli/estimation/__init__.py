"""Pose estimators: where the camera is in the pad frame, from detected marker corners.

One module per estimator (``ippe``, ``lmve``, ``joint``, ``area``, ``planar``) plus the shared
pieces: :mod:`.jacobian` (pixel Jacobians, covariance, Cramer-Rao bound), :mod:`.refine`
(IPPE candidates and Levenberg-Marquardt), :mod:`.noise` (the corner-noise model) and
:mod:`.attitude` (the autopilot's roll/pitch as a gravity direction in the camera frame).
See docs/estimators.md.
"""
