"""The synthetic camera: a camera model looking at a pad or board from a pose, imperfections
included, returning the 8-bit image and the exact truth of what it shows."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vlcli.pad.board import Board
from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.pad import Marker, Pad
from vlcli.synth.effects import Effects, occluded_mask
from vlcli.synth.poses import visible_markers
from vlcli.synth.raster import paint
from vlcli.synth.render import project, render
from vlcli.synth.target import PlanarTarget
from vlcli.synth.texture import Floor, floor_image
from vlcli.synth.world import (Motion, Surface, glare, project_scene, scene_to_camera,
                               shadow_factor, sun_direction)


@dataclass(frozen=True)
class MarkerTruth:
    marker: Marker
    corners_px: np.ndarray  # (4, 2) exact, OpenCV corner order
    occluded: float  # fraction of the marker's pixels behind occluders


@dataclass(frozen=True)
class Truth:
    """What a capture shows, exactly."""

    pose: CameraPose  # mid-exposure pose
    markers: tuple[MarkerTruth, ...]  # markers wholly inside the image
    corners_px: np.ndarray  # (M, 2) board inner corners inside the image (boards only)
    corner_ids: np.ndarray  # (M,) their indices in Board.corners_board_m() order
    corners_occluded: np.ndarray  # (M,) bool: behind an occluder
    occluders_px: tuple[np.ndarray, ...] = ()

    def marker(self, marker_id: int) -> MarkerTruth | None:
        return next((m for m in self.markers if m.marker.id == marker_id), None)

    @property
    def marker_ids(self) -> list[int]:
        return [m.marker.id for m in self.markers]

    def as_dict(self) -> dict:
        """For :attr:`vlcli.types.Frame.truth`."""
        return {"R_pad_cam": self.pose.R_pad_cam, "t_pad_cam_m": self.pose.t_pad_cam_m,
                "markers": {m.marker.id: m.corners_px for m in self.markers},
                "corners_px": self.corners_px, "corner_ids": self.corner_ids}


class SyntheticCamera:
    """``SyntheticCamera(camera, pad_or_board).capture(pose, effects, rng)``.

    ``mode`` and ``oversample`` are passed to :func:`vlcli.synth.render.render`; ``"fast"``
    (the default) renders 720p at camera rate, ``"exact"`` is the reference (figures in
    docs/performance.md).
    """

    def __init__(self, camera: CameraModel, target: PlanarTarget | Pad | Board, *,
                 mode: str = "fast", oversample: int = 3, surface: Surface | None = None):
        """``surface``: the height (N,) above the pad plane of pad points (N, 2), for a pad
        that does not lie flat (``vlcli.synth.as_built.AsBuilt.height_m``: paper curl);
        rendered in mode "fast"."""
        if isinstance(target, Pad):
            target = PlanarTarget.from_pad(target)
        elif isinstance(target, Board):
            target = PlanarTarget.from_board(target)
        self.camera, self.target = camera, target
        self.mode, self.oversample = mode, oversample
        self.surface = surface

    def scene(self, pose: CameraPose, effects: Effects, motion: Motion | None = None
              ) -> np.ndarray:
        """The ideal image (float32) of the target on the floor, before the camera's own
        effects: through a rolling shutter if ``motion`` and ``effects.rolling_shutter_s``
        say so, in the vehicle's shadow and the sun's glare if ``effects`` asks for them."""
        cam = self.camera
        background = effects.background
        if isinstance(background, str):
            background = floor_image(Floor(background, effects.background_seed), cam, pose)
        warp = scene_to_camera(cam, pose, surface=self.surface, motion=motion,
                               readout_s=effects.rolling_shutter_s)
        image = render(self.target, cam, pose, oversample=self.oversample,
                       background=background, mode="fast" if warp is not None else self.mode,
                       to_camera=warp)
        if effects.shadow_depth > 0 or effects.glare_level > 0:
            sun = sun_direction(effects.sun_elevation_deg, effects.sun_azimuth_deg)
            if effects.shadow_depth > 0:
                image *= shadow_factor(cam, pose, sun, effects.shadow_depth,
                                       effects.vehicle_span_m)
            if effects.glare_level > 0:
                image += glare(cam, pose, sun, effects.glare_level, effects.glare_width_deg,
                               self.target.bounds_m)
        return image

    def capture(self, pose: CameraPose | Sequence[CameraPose], effects: Effects | None = None,
                rng: np.random.Generator | None = None, *, motion: Motion | None = None
                ) -> tuple[np.ndarray, Truth]:
        """The uint8 image and its truth. Several poses: one exposure spanning them all
        (motion blur), their renders averaged; the truth is of the middle one. ``motion``
        (the camera's velocity and rates) drives the rolling shutter
        (``effects.rolling_shutter_s``): each row is seen at its own time, the middle row at
        the pose's."""
        effects = Effects() if effects is None else effects
        poses = [pose] if isinstance(pose, CameraPose) else list(pose)
        if not poses:
            raise ValueError("capture needs at least one pose")
        image = self.scene(poses[0], effects, motion)
        for p in poses[1:]:
            image += self.scene(p, effects, motion)
        image /= len(poses)
        cam = self.camera
        occluders = effects.occluder_polygons(rng, cam.width_px, cam.height_px)
        out = effects.apply(image, rng, occluders, center_px=(cam.cx, cam.cy))
        readout = effects.rolling_shutter_s if motion is not None else 0.0
        return out, self.truth(poses[len(poses) // 2], occluders, motion=motion,
                               readout_s=readout)

    def truth(self, pose: CameraPose, occluders: list[np.ndarray] = (), *,
              motion: Motion | None = None, readout_s: float = 0.0) -> Truth:
        cam = self.camera
        covered = None
        if len(occluders):
            covered = occluded_mask((cam.height_px, cam.width_px), occluders)
        markers = []
        seen = visible_markers(self.target, cam, pose)
        if seen and (self.surface is not None or (motion is not None and readout_s > 0)):
            corners = project_scene(np.concatenate([m.corners_pad_m()[:, :2] for m, _ in seen]),
                                    cam, pose, surface=self.surface, motion=motion,
                                    readout_s=readout_s)
            seen = [(m, corners[4 * i:4 * i + 4]) for i, (m, _) in enumerate(seen)]
        for marker, corners in seen:
            markers.append(MarkerTruth(marker, corners, _covered_fraction(covered, corners)))
        ids = np.zeros(0, np.int64)
        corners_px = np.zeros((0, 2))
        if self.target.points_m is not None and len(self.target.points_m):
            pts = self.target.points_m
            in_front = pose.pad_to_cam(pts)[:, 2] > 0
            px = project(pts, cam, pose)
            inside = in_front & (px[:, 0] >= 0) & (px[:, 0] <= cam.width_px - 1) \
                & (px[:, 1] >= 0) & (px[:, 1] <= cam.height_px - 1)
            ids, corners_px = np.nonzero(inside)[0], px[inside]
        hidden = np.zeros(len(ids), bool)
        if covered is not None and len(ids):
            r = np.rint(corners_px).astype(int)
            hidden = covered[r[:, 1], r[:, 0]]
        return Truth(pose, tuple(markers), corners_px, ids, hidden,
                     tuple(np.asarray(o, float) for o in occluders))


def _covered_fraction(covered: np.ndarray | None, corners_px: np.ndarray) -> float:
    if covered is None:
        return 0.0
    h, w = covered.shape
    inside = paint(np.zeros((h, w), np.uint8), [corners_px], [1]).astype(bool)
    n = inside.sum()
    return float((inside & covered).sum() / n) if n else 0.0
