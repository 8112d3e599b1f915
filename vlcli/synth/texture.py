"""Procedural floors lying in the pad plane, so they move in perspective with the camera.

A floor is a seeded, seamlessly tiling grey texture (spectral synthesis: shaped noise in the
Fourier domain is periodic by construction) repeated every ``period_m`` metres over the
plane z = 0. :func:`floor_image` looks it up through every pixel's ray, choosing between
mip levels by the pixel's footprint so distant floor averages out instead of aliasing.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose
from vlcli.synth.lens import centre_normalized, lens

KINDS = ("asphalt", "grass", "concrete")


@dataclass(frozen=True)
class Floor:
    """A textured floor: ``kind`` one of :data:`KINDS`, repeating every ``period_m``."""

    kind: str = "asphalt"
    seed: int = 0
    period_m: float = 4.0
    size_px: int = 1024  # texels across one period (4 mm per texel by default)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"floor kind must be one of {KINDS}, not {self.kind!r}")


def _field(rng: np.random.Generator, n: int, amplitude) -> np.ndarray:
    """Zero-mean, unit-deviation periodic noise with spectrum ``amplitude(f_cycles, angle)``."""
    f = np.fft.fftfreq(n) * n
    fx, fy = np.meshgrid(f, f)
    radius = np.hypot(fx, fy)
    radius[0, 0] = 1.0
    spectrum = np.fft.fft2(rng.standard_normal((n, n))) * amplitude(radius, np.arctan2(fy, fx))
    spectrum[0, 0] = 0.0
    out = np.real(np.fft.ifft2(spectrum))
    return (out - out.mean()) / (out.std() + 1e-12)


def _band(centre: float, width: float):
    return lambda f, a: np.exp(-0.5 * (np.log(f / centre) / width) ** 2)


# The large-scale variation lives in its own coarse texture whose period is not a multiple of
# the fine one, so the floor does not visibly repeat at a distance.
_COARSE_PERIODS = 9.71
_COARSE_PX = 256


@functools.lru_cache(maxsize=6)
def texture(kind: str, seed: int, size_px: int
            ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """The floor's fine and coarse mip pyramids (float32 grey levels; the coarse one is an
    offset added to the fine one), full size first, each level halved."""
    rng = np.random.default_rng(seed)
    n, c = size_px, _COARSE_PX
    smooth = lambda f, a: f ** -1.8
    if kind == "asphalt":  # fine grain and bright aggregate stones; faint mottling
        grain = _field(rng, n, lambda f, a: np.exp(-(f / (0.35 * n)) ** 2))
        stones = np.clip(_field(rng, n, _band(n / 6, 0.35)) - 1.2, 0, None)
        fine, coarse = 85 + 14 * grain + 40 * stones, 8 * _field(rng, c, smooth)
    elif kind == "grass":  # blades along a prevailing direction, darker clumps
        lean = rng.uniform(0, math.pi)
        blades = _field(rng, n, lambda f, a: _band(n / 10, 0.5)(f, a)
                        * (0.25 + np.abs(np.cos(a - lean)) ** 6))
        clumps = _field(rng, n, _band(n / 40, 0.6))
        fine, coarse = 80 + 22 * blades + 8 * clumps, 14 * _field(rng, c, smooth)
    else:  # concrete: smooth, light, little contrast
        grain = _field(rng, n, lambda f, a: np.exp(-(f / (0.25 * n)) ** 2))
        fine, coarse = 150 + 6 * grain, 10 * _field(rng, c, smooth)
    return _pyramid(np.clip(fine, 0, 255)), _pyramid(coarse)


def _pyramid(image: np.ndarray) -> tuple[np.ndarray, ...]:
    levels = [image.astype(np.float32)]
    while levels[-1].shape[0] > 1:  # 2x2 means keep every level seamlessly periodic
        a = levels[-1]
        levels.append(0.25 * (a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2]))
    for level in levels:
        level.setflags(write=False)
    return tuple(levels)


def texel_coordinates(camera: CameraModel, pose: CameraPose, texels_per_m: float):
    """Where each pixel centre's ray meets the plane z = 0, in texels (u along pad x, v along
    pad -y), (H, W) float32 each, and the mask of rays that meet it in front of the camera."""
    import cv2

    xy = centre_normalized(camera)
    R, t = pose.R_pad_cam, pose.t_pad_cam_m
    # pad point = t + s R n with s = -t_z / (R n)_z: a homography of n = (x, y, 1)
    G = np.array([t[0] * R[2] - t[2] * R[0], t[1] * R[2] - t[2] * R[1], R[2]])
    G = np.diag([texels_per_m, -texels_per_m, 1.0]) @ G
    uv = cv2.perspectiveTransform(xy, G)
    # (R n)_z is linear in n: if it has the right sign at the view box's corners, it has it
    # at every pixel (no horizon in view).
    sign = -1.0 if t[2] > 0 else 1.0
    xmin, xmax, ymin, ymax = lens(camera).box
    box = np.array([[xmin, ymin, 1], [xmin, ymax, 1], [xmax, ymin, 1], [xmax, ymax, 1]])
    if (sign * (box @ R[2]) > 0).all():
        hit = np.ones(xy.shape[:2], bool)
    else:
        hit = sign * (R[2, 0] * xy[..., 0] + R[2, 1] * xy[..., 1] + np.float32(R[2, 2])) > 0
    return uv[..., 0], uv[..., 1], hit


def floor_image(floor: Floor, camera: CameraModel, pose: CameraPose,
                sky: float = 200.0) -> np.ndarray:
    """The floor as seen from ``pose`` (H, W) float32; rays above the horizon see ``sky``."""
    fine, coarse = texture(floor.kind, floor.seed, floor.size_px)
    texels_per_m = floor.size_px / floor.period_m
    tu, tv, hit = texel_coordinates(camera, pose, texels_per_m)
    lod = _level_of_detail(tu, tv, hit)
    out = _lookup(fine, tu, tv, lod)
    ratio = _COARSE_PX / (floor.period_m * _COARSE_PERIODS) / texels_per_m
    out += _lookup(coarse, tu * np.float32(ratio), tv * np.float32(ratio), lod + math.log2(ratio))
    if not hit.all():
        out[~hit] = sky
    return out


def _lookup(levels, tu: np.ndarray, tv: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """Trilinear lookup at texel coordinates of level 0: bilinear in the two mip levels
    around ``lod``, blended."""
    size = np.float32(levels[0].shape[0])
    # Into [0, size): remap wraps, but is several times slower on coordinates outside.
    tu = tu - size * np.floor(tu / size)
    tv = tv - size * np.floor(tv / size)
    lod = np.clip(lod, 0, len(levels) - 1)
    row_lo, row_hi = lod.min(axis=1), lod.max(axis=1)
    if row_hi.max() == row_lo.min() == int(row_lo.min()):  # one level everywhere
        return _sample(levels, int(row_lo.min()), tu, tv)
    out = np.zeros(tu.shape, np.float32)
    for level in range(int(row_lo.min()), int(np.ceil(row_hi.max())) + 1):
        rows = np.nonzero((row_lo < level + 1) & (row_hi > level - 1))[0]
        if len(rows) == 0:
            continue
        r0, r1 = rows[0], rows[-1] + 1
        weight = np.maximum(0, 1 - np.abs(lod[r0:r1] - level))
        out[r0:r1] += weight * _sample(levels, level, tu[r0:r1], tv[r0:r1])
    return out


def _sample(levels, level: int, tu: np.ndarray, tv: np.ndarray) -> np.ndarray:
    import cv2

    scale = np.float32(0.5 ** level)
    return cv2.remap(levels[level], tu * scale - 0.5, tv * scale - 0.5, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_WRAP)


def _level_of_detail(tu, tv, hit) -> np.ndarray:
    """Mip level per pixel: log2 of the texels one pixel step spans, from an 8 px grid."""
    import cv2

    h, w = tu.shape
    step = 8
    gu, gv = tu[::step, ::step].astype(np.float64), tv[::step, ::step].astype(np.float64)
    if gu.shape[0] < 2 or gu.shape[1] < 2:
        return np.zeros((h, w), np.float32)
    du = np.hypot(np.diff(gu, axis=1), np.diff(gv, axis=1))[:-1, :]
    dv = np.hypot(np.diff(gu, axis=0), np.diff(gv, axis=0))[:, :-1]
    ok = hit[::step, ::step][:-1, :-1] & hit[::step, ::step][1:, 1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        lod = np.log2(np.maximum(du, dv) / step)
    lod = np.where(ok & np.isfinite(lod), lod, 30.0).astype(np.float32)
    return cv2.resize(lod, (w, h), interpolation=cv2.INTER_LINEAR)
