"""The synthetic camera: pads and boards rendered by a camera model from a known pose.

Start with :class:`SyntheticCamera` (docs/synth.md); :func:`vlcli.synth.render.render` and
:func:`project` are the renderer and its ground truth underneath. (``render`` is not
re-exported here: it would hide the module of the same name.)
"""

from vlcli.synth.capture import MarkerTruth, SyntheticCamera, Truth
from vlcli.synth.effects import Effects
from vlcli.synth.poses import interpolate_poses, sample_pose, view_of, visible_markers
from vlcli.synth.render import project
from vlcli.synth.target import PlanarTarget
from vlcli.synth.texture import Floor, floor_image

__all__ = ["Effects", "Floor", "MarkerTruth", "PlanarTarget", "SyntheticCamera", "Truth",
           "floor_image", "interpolate_poses", "project", "sample_pose", "view_of",
           "visible_markers"]
