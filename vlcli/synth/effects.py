"""What a real camera adds to the ideal image: pure functions on float images (grey levels
0-255), randomness only from a seeded ``numpy.random.Generator``.

:class:`Effects` gathers them with sensible defaults; :meth:`Effects.apply` runs them in the
order light meets them: occluders in front of the lens, optics (motion blur, defocus, lens
blur, vignetting), then the sensor (exposure, noise), the camera's gamma, and quantisation.
The scene (pad and floor) is drawn before, by :class:`vlcli.synth.capture.SyntheticCamera`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from vlcli.synth.raster import paint


def add_noise(image: np.ndarray, rng: np.random.Generator, sigma: float,
              shot: float = 0.0) -> np.ndarray:
    """Sensor noise: Gaussian read noise of ``sigma`` grey levels plus shot noise whose
    variance grows ``shot`` grey levels² per grey level of signal."""
    image = np.asarray(image, dtype=np.float32)
    # In place on two frame-sized buffers (the same float32 operations as
    # image + sqrt(sigma² + shot * max(image, 0)) * normal, bit for bit).
    std = np.maximum(image, 0)
    std *= np.float32(shot)
    std += np.float32(sigma * sigma)
    np.sqrt(std, out=std)
    noise = rng.standard_normal(image.shape, dtype=np.float32)
    noise *= std
    noise += image
    return noise


def gaussian_blur(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """Lens and sensor softness: Gaussian blur of ``sigma_px``."""
    import cv2

    if sigma_px <= 0:
        return image
    return cv2.GaussianBlur(np.asarray(image, np.float32), (0, 0), sigma_px,
                            borderType=cv2.BORDER_REFLECT)


def disc_kernel(radius_px: float) -> np.ndarray:
    """A normalised disc (pillbox) of ``radius_px``, its rim anti-aliased."""
    r = max(float(radius_px), 1e-3)
    n = math.ceil(r) + 1
    k = 8  # sub-samples per kernel pixel
    o = (np.arange(k) + 0.5) / k - 0.5
    c = np.arange(-n, n + 1)
    x = (c[:, None] + o[None, :]).ravel()
    inside = (x[None, :] ** 2 + x[:, None] ** 2 <= r * r).astype(np.float32)
    kernel = inside.reshape(2 * n + 1, k, 2 * n + 1, k).mean(axis=(1, 3))
    return kernel / kernel.sum()


def defocus(image: np.ndarray, radius_px: float) -> np.ndarray:
    """Out of focus: every point spread over a disc of ``radius_px`` (circle of confusion)."""
    import cv2

    if radius_px <= 0:
        return image
    return cv2.filter2D(np.asarray(image, np.float32), -1, disc_kernel(radius_px),
                        borderType=cv2.BORDER_REFLECT)


def line_kernel(length_px: float, angle_deg: float) -> np.ndarray:
    """A normalised straight streak ``length_px`` long at ``angle_deg`` (image x toward y),
    centred on the kernel's centre pixel."""
    length = max(float(length_px), 1e-3)
    n = math.ceil(length / 2) + 1
    a = math.radians(angle_deg)
    m = 64 * math.ceil(length)
    t = (np.arange(m) + 0.5) / m - 0.5
    x, y = n + t * length * math.cos(a), n + t * length * math.sin(a)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    kernel = np.zeros((2 * n + 1, 2 * n + 1), np.float64)
    for dx, dy, weight in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)),
                           (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
        np.add.at(kernel, (y0 + dy, x0 + dx), weight)
    return (kernel / kernel.sum()).astype(np.float32)


def motion_blur(image: np.ndarray, length_px: float, angle_deg: float = 0.0) -> np.ndarray:
    """The image smeared along a straight line ``length_px`` long (a streak in one frame).
    For the true blur of a moving camera, average renders over the exposure instead
    (:meth:`vlcli.synth.capture.SyntheticCamera.capture` with several poses)."""
    import cv2

    if length_px <= 0:
        return image
    return cv2.filter2D(np.asarray(image, np.float32), -1, line_kernel(length_px, angle_deg),
                        borderType=cv2.BORDER_REFLECT)


def vignette(image: np.ndarray, strength: float, center_px: tuple[float, float] | None = None
             ) -> np.ndarray:
    """Darkening toward the edges: the factor falls as 1 - strength * (r / r_corner)², so the
    farthest image corner from ``center_px`` (default: the image centre) keeps 1 - strength."""
    if strength <= 0:
        return image
    h, w = image.shape[:2]
    center = center_px if center_px is not None else ((w - 1) / 2, (h - 1) / 2)
    return np.asarray(image, np.float32) * _vignette(h, w, float(strength), tuple(center))


@functools.lru_cache(maxsize=4)
def _vignette(h: int, w: int, strength: float, center: tuple[float, float]) -> np.ndarray:
    cx, cy = center
    r2_corner = max((x - cx) ** 2 + (y - cy) ** 2 for x in (0, w - 1) for y in (0, h - 1))
    yy, xx = np.ogrid[:h, :w]
    factor = 1 - strength * ((xx - cx) ** 2 + (yy - cy) ** 2) / max(r2_corner, 1e-12)
    factor = factor.astype(np.float32)
    factor.setflags(write=False)
    return factor


def expose(image: np.ndarray, gain: float) -> np.ndarray:
    """Exposure: light times ``gain`` (2 = one stop brighter), saturating at 255."""
    return np.minimum(np.asarray(image, np.float32) * np.float32(gain), 255)


def low_light(image: np.ndarray, rng: np.random.Generator, light: float, exposure: float,
              sigma: float, shot: float) -> np.ndarray:
    """Dim light: the sensor collects ``light`` times the daylight signal, adds its read and
    shot noise to that, and the camera's gain (1 / ``light``) brings it back up, noise and all:
    the read noise grows as 1 / light, the shot noise as 1 / sqrt(light). Saturates at 255
    after the gain."""
    signal = np.asarray(image, np.float32) * np.float32(exposure * light)
    if sigma > 0 or shot > 0:
        signal = add_noise(signal, rng, sigma, shot)
    return np.minimum(signal / np.float32(light), 255)


def apply_gamma(image: np.ndarray, gamma: float) -> np.ndarray:
    """The camera's tone curve: 255 * (I / 255) ** (1 / gamma); gamma 1 leaves it linear."""
    if gamma == 1:
        return image
    x = np.clip(np.asarray(image, np.float32) / 255, 0, 1)
    return 255 * x ** np.float32(1 / gamma)


def occlude(image: np.ndarray, polygons_px: list[np.ndarray], level: float | list[float] = 30.0,
            oversample: int = 4) -> np.ndarray:
    """Opaque things in front of the lens: ``polygons_px`` (closed outlines in pixels) painted
    over the image in grey ``level`` (one per polygon or one for all), edges anti-aliased."""
    import cv2

    if not polygons_px:
        return image
    h, w = image.shape[:2]
    k = int(oversample)
    levels = np.broadcast_to(np.asarray(level, dtype=np.float32), (len(polygons_px),))
    out = np.asarray(image, np.float32).copy()
    for polygon, value in zip(polygons_px, levels):
        alpha = paint(np.zeros((h * k, w * k), np.uint8), [np.asarray(polygon, float)], [255],
                      scale=k)
        alpha = cv2.resize(alpha, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
        out += alpha * (value - out)
    return out


def occluded_mask(shape: tuple[int, int], polygons_px: list[np.ndarray]) -> np.ndarray:
    """Pixels whose centre an occluder covers (bool, ``shape`` = (H, W))."""
    mask = np.zeros(shape, np.uint8)
    paint(mask, [np.asarray(p, float) for p in polygons_px], [1] * len(polygons_px))
    return mask.astype(bool)


def random_occluders(rng: np.random.Generator, width_px: int, height_px: int, count: int,
                     size_px: float = 60.0) -> list[np.ndarray]:
    """``count`` irregular blobs (leaves, a landing leg, a hand) about ``size_px`` across, at
    random places in the image."""
    out = []
    for _ in range(count):
        centre = rng.uniform([0, 0], [width_px, height_px])
        m = int(rng.integers(7, 13))
        angles = np.sort(rng.uniform(0, 2 * math.pi, m))
        radii = size_px / 2 * rng.uniform(0.5, 1.0, m)
        out.append(centre + np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    return out


def quantize(image: np.ndarray) -> np.ndarray:
    """Round to the 8-bit grey levels a camera delivers."""
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class Effects:
    """A camera's imperfections. Defaults: a decent small camera in daylight over asphalt.
    :meth:`none` gives the ideal image on a plain grey floor."""

    background: str | float = "asphalt"  # a floor kind (vlcli.synth.texture.KINDS) or a grey level
    background_seed: int = 0  # which floor: fixed per scene, not per frame
    noise_sigma: float = 1.5  # read noise, grey levels
    shot_noise: float = 0.02  # shot-noise variance per grey level of signal
    blur_sigma_px: float = 0.5  # lens and sensor softness (Gaussian)
    defocus_px: float = 0.0  # radius of the circle of confusion
    motion_blur_px: float = 0.0  # streak length
    motion_blur_deg: float = 0.0  # streak direction (image x toward y)
    exposure: float = 1.0  # gain on the light
    gamma: float = 1.0  # tone curve (2.2: sRGB-like)
    vignetting: float = 0.15  # brightness lost in the image corners
    occluders: tuple[np.ndarray, ...] = field(default=(), compare=False)  # outlines in pixels
    random_occluders: int = 0  # blobs placed at random each frame
    occluder_size_px: float = 80.0
    occluder_level: float = 35.0
    # The imperfect world (vlcli.synth.world; off unless set):
    light_level: float = 1.0  # light relative to daylight; the camera's gain makes up for it
    rolling_shutter_s: float = 0.0  # readout, first row to last (capture's ``motion``)
    shadow_depth: float = 0.0  # share of the light the vehicle's shadow takes
    vehicle_span_m: float = 0.45  # its motor-to-motor diagonal
    glare_level: float = 0.0  # grey levels the sun's reflection adds at its mirror point
    glare_width_deg: float = 4.0  # the pad's gloss: the reflection's angular spread (sigma)
    sun_elevation_deg: float = 55.0
    sun_azimuth_deg: float = 30.0  # in the pad frame, counter-clockwise from +x

    @classmethod
    def none(cls) -> Effects:
        return cls(background=96.0, noise_sigma=0.0, shot_noise=0.0, blur_sigma_px=0.0,
                   vignetting=0.0)

    def with_(self, **changes) -> Effects:
        return replace(self, **changes)

    def occluder_polygons(self, rng: np.random.Generator | None, width_px: int,
                          height_px: int) -> list[np.ndarray]:
        polygons = [np.asarray(p, float) for p in self.occluders]
        if self.random_occluders:
            polygons += random_occluders(_rng(rng), width_px, height_px, self.random_occluders,
                                         self.occluder_size_px)
        return polygons

    def apply(self, image: np.ndarray, rng: np.random.Generator | None = None,
              occluders: list[np.ndarray] | None = None,
              center_px: tuple[float, float] | None = None) -> np.ndarray:
        """Everything after the scene, on an ideal float image; returns uint8."""
        h, w = image.shape[:2]
        if occluders is None:
            occluders = self.occluder_polygons(rng, w, h)
        out = occlude(image, occluders, self.occluder_level)
        out = motion_blur(out, self.motion_blur_px, self.motion_blur_deg)
        out = defocus(out, self.defocus_px)
        out = gaussian_blur(out, self.blur_sigma_px)
        out = vignette(out, self.vignetting, center_px)
        if self.light_level != 1:
            out = low_light(out, _rng(rng), self.light_level, self.exposure, self.noise_sigma,
                            self.shot_noise)
            return quantize(apply_gamma(out, self.gamma))
        out = expose(out, self.exposure)
        if self.noise_sigma > 0 or self.shot_noise > 0:
            out = add_noise(out, _rng(rng), self.noise_sigma, self.shot_noise)
        return quantize(apply_gamma(out, self.gamma))


class AutoExposure:
    """A camera's auto-exposure: meters each frame's mean grey level and, when it is off its
    target by more than half a step, moves the exposure one step (``step_ev`` stops) toward
    it, effective from the next frame: the brightness of a scene that changes (the white pad
    filling the view) comes in visible steps, a frame late."""

    def __init__(self, target_level: float = 110.0, step_ev: float = 1 / 3,
                 exposure: float = 1.0, lo: float = 1 / 16, hi: float = 16.0):
        self.target_level, self.step_ev = target_level, step_ev
        self.exposure, self.lo, self.hi = exposure, lo, hi

    def meter(self, image: np.ndarray) -> float:
        """Update from a delivered frame; returns the exposure for the next one."""
        mean = float(np.mean(image))
        error_ev = math.log2(self.target_level / max(mean, 0.5))
        if abs(error_ev) > self.step_ev / 2:
            step = 2 ** math.copysign(self.step_ev, error_ev)
            self.exposure = min(self.hi, max(self.lo, self.exposure * step))
        return self.exposure


def _rng(rng: np.random.Generator | None) -> np.random.Generator:
    if rng is None:
        raise ValueError("these effects are random: pass rng=numpy.random.default_rng(seed)")
    return rng
