"""Moved to :mod:`vlcli.detection.aruco`; kept so that old imports keep working."""

from vlcli.detection.aruco import MarkerHit, default_parameters, detect_pad_markers  # noqa: F401
