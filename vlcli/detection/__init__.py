"""Detectors: from an image to :class:`vlcli.types.Detection` objects, each pairing image points
with their pad-frame positions.

:mod:`.aruco` finds a pad's ArUco/AprilTag markers (nested ones included), :mod:`.squares` seed
001's nested-squares pattern. The plugins in ``vl_plugins.aruco`` and ``vl_plugins.squares``
register them as ``--detector aruco`` and ``--detector squares``.
"""
