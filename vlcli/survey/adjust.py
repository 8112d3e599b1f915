"""The bundle adjustment: every marker's pose in the pad's plane, jointly with each photo's
camera pose, from the detected marker corners (the camera's intrinsics held as calibrated).

A *body* is what is printed as one piece: a marker and the markers nested in it. Each body
moves rigidly in the pad's plane from where the pad file puts it: a shift (dx, dy), a turn
dtheta about its nominal centre and, with ``fit_scale``, a scale 1 + ds. Photos see the pad only
up to a rigid motion of the plane (and up to scale: a bigger pad seen from further away looks
the same), so a gauge fixes what photos cannot: by default the bodies' mean shift and mean turn
are zero (and their mean scale is the pad file's), so the surveyed pad is the as-built one
placed where it best overlays the pad file; with ``reference`` one body is held where the pad
file puts it instead. scipy's ``least_squares`` solves it with the Jacobian's sparsity pattern
(each corner depends on one camera and one body); the covariance is the Gauss-Newton one,
scaled by the residual per degree of freedom.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.pad import Marker

CAMERA_PARAMS = 6  # rotation vector, translation (OpenCV's pad-to-camera rvec, tvec)


@dataclass(frozen=True)
class Body:
    """Markers printed as one piece, the first the outermost; the rest nest in it."""

    markers: tuple[Marker, ...]

    @property
    def anchor_m(self) -> np.ndarray:
        return np.asarray(self.markers[0].center_m, dtype=float)

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(m.id for m in self.markers)


@dataclass(frozen=True)
class Observation:
    """One marker's four corners seen in one photo."""

    photo: int
    body: int
    marker: Marker
    corners_px: np.ndarray  # (4, 2), OpenCV's corner order


@dataclass(frozen=True)
class Adjustment:
    """The solution, in the gauge asked for."""

    anchors_m: np.ndarray  # (B, 2) each body's nominal centre, what it turns about
    shift_m: np.ndarray  # (B, 2) each body's shift (dx, dy)
    turn_rad: np.ndarray  # (B,) each body's turn about its nominal centre
    scale: np.ndarray  # (B,) each body's ds (zeros unless fitted)
    # (B k, B k) of every body's (dx, dy, dtheta[, ds]) in turn; zero for a reference body
    covariance: np.ndarray
    poses: tuple[CameraPose, ...]  # each photo's camera pose
    residuals_px: np.ndarray  # (O, 4, 2) projected minus detected corners, per observation
    rms_px: float
    sigma0: float  # residual per degree of freedom (px): what the covariance is scaled by
    dof: int
    evaluations: int
    gauge: str  # "centroid" or "marker N"

    @property
    def params_per_body(self) -> int:
        return self.covariance.shape[0] // len(self.anchors_m)

    def body_covariance(self, body: int) -> np.ndarray:
        """(k, k) of this body's (dx, dy, dtheta[, ds])."""
        k = self.params_per_body
        return self.covariance[body * k:(body + 1) * k, body * k:(body + 1) * k]

    def moved(self, body: int, points_m: np.ndarray) -> np.ndarray:
        """Nominal pad points (N, 2) of ``body`` where the pad as built has them."""
        return moved(np.asarray(points_m, dtype=float), self.anchors_m[body], self.shift_m[body],
                     self.turn_rad[body], self.scale[body])


def moved(points_m, anchor_m, shift_m, turn_rad, ds):
    """Points (..., N, 2) turned by ``turn_rad`` and scaled by 1 + ``ds`` about ``anchor_m``,
    then shifted by ``shift_m``; every argument broadcasts over the leading axes."""
    turn, ds = np.asarray(turn_rad, dtype=float), np.asarray(ds, dtype=float)
    cos, sin = np.cos(turn)[..., None], np.sin(turn)[..., None]
    anchor = np.asarray(anchor_m, dtype=float)[..., None, :]
    rel = (points_m - anchor) * (1.0 + ds)[..., None, None]
    turned = np.stack([cos * rel[..., 0] - sin * rel[..., 1],
                       sin * rel[..., 0] + cos * rel[..., 1]], axis=-1)
    return anchor + np.asarray(shift_m, dtype=float)[..., None, :] + turned


def bodies_of(markers: tuple[Marker, ...]) -> list[Body]:
    """The pad's markers grouped into bodies: each nested marker with its outermost one."""
    by_id = {(m.dictionary, m.id): m for m in markers}

    def root(m: Marker) -> Marker:
        seen = set()
        while m.nested_in is not None and (m.dictionary, m.nested_in) in by_id \
                and m.id not in seen:
            seen.add(m.id)
            m = by_id[(m.dictionary, m.nested_in)]
        return m

    groups: dict[tuple[str, int], list[Marker]] = {}
    for m in markers:
        r = root(m)
        groups.setdefault((r.dictionary, r.id), [r])
        if m is not r:
            groups[(r.dictionary, r.id)].append(m)
    return [Body(tuple(g)) for g in groups.values()]


def adjust(camera: CameraModel, bodies: list[Body], observations: list[Observation],
           initial: list[CameraPose], *, fit_scale: bool = False,
           reference: int | None = None) -> Adjustment:
    """Solve for every body's pose and every photo's camera pose. ``reference`` (a body
    index) is held at its nominal pose; otherwise the centroid gauge (module docstring)."""
    held = reference if reference is not None else _most_seen(observations, len(bodies))
    solved = _solve(camera, bodies, observations, initial, fit_scale, held)
    if reference is not None:
        return dataclasses.replace(solved, gauge=f"marker {bodies[reference].markers[0].id}")
    return _to_centroid(solved, fit_scale)


def _most_seen(observations: list[Observation], n_bodies: int) -> int:
    return int(np.argmax(np.bincount([o.body for o in observations], minlength=n_bodies)))


def _solve(camera: CameraModel, bodies: list[Body], observations: list[Observation],
           initial: list[CameraPose], fit_scale: bool, held: int) -> Adjustment:
    """The adjustment with body ``held`` at its nominal pose: a gauge that leaves the problem
    well posed (the centroid gauge is reached from it exactly, by :func:`_to_centroid`)."""
    import scipy.sparse
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    n_photos, n_bodies = len(initial), len(bodies)
    k = 4 if fit_scale else 3
    free = [b for b in range(n_bodies) if b != held]
    column = {b: n_photos * CAMERA_PARAMS + i * k for i, b in enumerate(free)}
    n_params = n_photos * CAMERA_PARAMS + len(free) * k
    anchors = np.array([b.anchor_m for b in bodies]).reshape(-1, 2)
    nominal = np.array([o.marker.corners_pad_m()[:, :2] for o in observations])  # (O, 4, 2)
    detected = np.array([o.corners_px for o in observations], dtype=float)  # (O, 4, 2)
    obs_body = np.array([o.body for o in observations])
    by_photo = [np.array([i for i, o in enumerate(observations) if o.photo == j], dtype=int)
                for j in range(n_photos)]

    def unpack(x: np.ndarray):
        shift, turn, ds = np.zeros((n_bodies, 2)), np.zeros(n_bodies), np.zeros(n_bodies)
        for b, c in column.items():
            shift[b], turn[b] = x[c:c + 2], x[c + 2]
            if fit_scale:
                ds[b] = x[c + 3]
        return shift, turn, ds

    def residuals(x: np.ndarray) -> np.ndarray:
        shift, turn, ds = unpack(x)
        pad_xy = moved(nominal, anchors[obs_body], shift[obs_body], turn[obs_body],
                       ds[obs_body])
        out = np.zeros((len(observations), 4, 2))
        for j, rows in enumerate(by_photo):
            if not len(rows):
                continue
            pts = np.concatenate([pad_xy[rows].reshape(-1, 2), np.zeros((4 * len(rows), 1))],
                                 axis=1)
            cam = x[j * CAMERA_PARAMS:(j + 1) * CAMERA_PARAMS]
            in_cam = pts @ Rotation.from_rotvec(cam[:3]).as_matrix().T + cam[3:]
            out[rows] = camera.project(in_cam).reshape(-1, 4, 2)
        return (out - detected).ravel()

    pattern = scipy.sparse.lil_matrix((8 * len(observations), n_params), dtype=np.int8)
    for i, o in enumerate(observations):
        rows = slice(8 * i, 8 * i + 8)
        pattern[rows, o.photo * CAMERA_PARAMS:(o.photo + 1) * CAMERA_PARAMS] = 1
        if o.body in column:
            pattern[rows, column[o.body]:column[o.body] + k] = 1
    x0 = np.zeros(n_params)
    for j, pose in enumerate(initial):
        rvec, tvec = pose.rvec_tvec
        x0[j * CAMERA_PARAMS:(j + 1) * CAMERA_PARAMS] = np.concatenate([rvec, tvec])
    result = least_squares(residuals, x0, jac_sparsity=pattern.tocsr(), method="trf",
                           x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=100,
                           tr_options={"regularize": False})
    x, image = result.x, result.fun
    dof = max(len(image) - n_params, 1)
    sigma0 = math.sqrt(float(image @ image) / dof)
    J = result.jac.toarray() if hasattr(result.jac, "toarray") else np.asarray(result.jac)
    _, s, vt = np.linalg.svd(J, full_matrices=False)
    keep = s > s[0] * 1e-12
    full = (vt[keep].T / s[keep] ** 2) @ vt[keep] * sigma0 ** 2
    covariance = np.zeros((n_bodies * k, n_bodies * k))  # the held body's rows stay 0
    index = np.concatenate([np.arange(b * k, b * k + k) for b in free]).astype(int) \
        if free else np.zeros(0, int)
    cols = np.concatenate([np.arange(column[b], column[b] + k) for b in free]).astype(int) \
        if free else np.zeros(0, int)
    covariance[np.ix_(index, index)] = full[np.ix_(cols, cols)]
    shift, turn, ds = unpack(x)
    poses = tuple(CameraPose.from_rvec_tvec(x[j * 6:j * 6 + 3], x[j * 6 + 3:j * 6 + 6])
                  for j in range(n_photos))
    res = image.reshape(-1, 4, 2)
    rms = float(np.sqrt(np.mean(np.sum(res ** 2, axis=2))))
    return Adjustment(anchors, shift, turn, ds, covariance, poses, res, rms, sigma0, dof,
                      int(result.nfev), f"marker {bodies[held].markers[0].id}")


def _similarity(a: Adjustment, fit_scale: bool):
    """The turn, scale and shift of the plane that bring the bodies' mean shift and mean turn
    (and mean scale) to zero, and the bodies' poses after it."""
    def apply(params: np.ndarray):
        p = params.reshape(len(a.anchors_m), -1)
        shift, turn = p[:, :2], p[:, 2]
        ds = p[:, 3] if fit_scale else np.zeros(len(p))
        phi = -turn.mean()
        grow = 1.0 / np.mean(1.0 + ds)
        R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
        built = a.anchors_m + shift
        t = a.anchors_m.mean(axis=0) - grow * R @ built.mean(axis=0)
        out = np.column_stack([grow * built @ R.T + t - a.anchors_m, turn + phi]
                              + ([(1.0 + ds) * grow - 1.0] if fit_scale else []))
        return out.ravel(), (phi, grow, t)
    return apply


def _to_centroid(a: Adjustment, fit_scale: bool) -> Adjustment:
    """``a`` carried to the centroid gauge, its covariance with it (the gauge change's
    Jacobian on both sides, taken numerically: the change is smooth and small)."""
    from vlcli.geometry import rot_z

    k = a.covariance.shape[0] // len(a.anchors_m)
    params = np.column_stack([a.shift_m, a.turn_rad] + ([a.scale] if fit_scale else [])).ravel()
    apply = _similarity(a, fit_scale)
    out, (phi, grow, t) = apply(params)
    T = np.empty((len(params), len(params)))
    for i in range(len(params)):
        step = np.zeros(len(params))
        step[i] = 1e-7
        T[:, i] = (apply(params + step)[0] - apply(params - step)[0]) / 2e-7
    p = out.reshape(len(a.anchors_m), k)
    R3 = rot_z(phi)
    poses = tuple(CameraPose(R3 @ pose.R_pad_cam,
                             grow * R3 @ pose.t_pad_cam_m + np.array([t[0], t[1], 0.0]))
                  for pose in a.poses)
    return dataclasses.replace(a, shift_m=p[:, :2], turn_rad=p[:, 2],
                               scale=p[:, 3] if fit_scale else a.scale,
                               covariance=T @ a.covariance @ T.T, poses=poses, gauge="centroid")
