"""Photos to what the bundle adjustment needs: each photo's marker corners (the project's
detector) and a first camera pose from the pad file as it stands (``joint``'s fit, without
the validity gate: a pad as built is what the gate would refuse)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from vlcli import plugins
from vlcli.camera import CameraModel
from vlcli.estimation import fit
from vlcli.geometry import CameraPose
from vlcli.pad import Pad
from vlcli.pipeline.inputs import Item
from vlcli.types import Detection

Progress = Callable[[int, int], None]  # (photos done, photos in all)


@dataclass(frozen=True)
class Photo:
    name: str
    detections: tuple[Detection, ...]
    pose: CameraPose | None  # first guess, from the nominal pad; None: no pad marker found


def observe(items: Iterable[Item], pad: Pad, camera: CameraModel, *, detector: str = "aruco",
            total: int | None = None, progress: Progress | None = None,
            registry: plugins.Registry | None = None) -> list[Photo]:
    """Detect the pad's markers in every photo (already checked readable and of the camera's
    size) and fit each photo's camera pose to the nominal pad."""
    registry = registry or plugins.registry()
    find = registry.get("detectors", detector).factory(pad, camera)
    photos = []
    for item in items:
        detections = tuple(d for d in find.detect(item.image) if d.kind == "aruco")
        solved = fit.solve(camera, list(detections)) if detections else None
        photos.append(Photo(item.name, detections, None if solved is None else solved.pose))
        if progress is not None:
            progress(len(photos), total or len(photos))
    return photos
