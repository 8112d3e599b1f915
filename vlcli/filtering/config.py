"""What a filter factory is given (``register_filters``: ``factory(config)``)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

from vlcli.errors import InputError


@dataclass(frozen=True)
class FilterConfig:
    """Filter settings; every field has a default that suits a multirotor landing.

    A filter reads the fields it understands; a third-party filter may ignore them all.
    """

    # Process noise: white acceleration of the pad relative to the vehicle (the vehicle's own
    # acceleration), as a spectral density's square root, (m/s^2)/sqrt(Hz).
    accel_sigma_mps2: float = 1.0
    # How fast the pad's heading may seem to wander (the autopilot's yaw drifts), rad/sqrt(s).
    yaw_drift_sigma_rad: float = math.radians(1.0)
    # Roll and pitch error of the autopilot's attitude: it tilts the line of sight.
    attitude_sigma_rad: float = math.radians(0.5)
    rangefinder_sigma_m: float = 0.02
    # Below this height above the pad the rangefinder, not vision, gives the height (seed 001's
    # ultrasonic sensor for the last metres); above it plus the hysteresis, vision again.
    rangefinder_takeover_m: float = 0.5
    rangefinder_hysteresis_m: float = 0.1
    rangefinder_max_tilt_rad: float = math.radians(45.0)
    # Outlier gate: the probability of the chi-square distribution (as many degrees of
    # freedom as the update has) below which a measurement's Mahalanobis distance must fall.
    gate_probability: float = 0.999
    # This many rejections in a row mean the filter, not the measurements, is wrong: restart.
    reset_after_rejections: int = 5
    # Older than this since the last accepted vision update, the state is not valid.
    stale_limit_s: float = 1.0
    init_velocity_sigma_mps: float = 1.0
    # With the vehicle's own velocity (LOCAL_POSITION_NED) the filter estimates the pad's
    # velocity over ground instead (docs/filters.md, "moving pad"): its white acceleration
    # (a truck braking, a boat turning), (m/s^2)/sqrt(Hz); the autopilot's velocity error; and
    # how fast the pad may be moving when first seen (a truck at 15 km/h is 4.2 m/s).
    pad_accel_sigma_mps2: float = 0.5
    vehicle_velocity_sigma_mps: float = 0.1
    init_pad_velocity_sigma_mps: float = 5.0

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InputError(f"must be a finite number >= 0, not {value!r}",
                                 field=f"filter.{f.name}")
        if not 0.0 < self.gate_probability < 1.0:
            raise InputError(f"must be between 0 and 1, not {self.gate_probability!r}",
                             field="filter.gate_probability")


def filter_config(config: FilterConfig | Mapping[str, Any] | Any = None) -> FilterConfig:
    """A :class:`FilterConfig` from itself, ``None`` (the defaults), a mapping of overrides
    (e.g. from ``--set filter.accel_sigma_mps2=2``; unknown names are an ``InputError``), or
    any other object, whose attributes named like FilterConfig's fields are taken."""
    if config is None:
        return FilterConfig()
    if isinstance(config, FilterConfig):
        return config
    known = {f.name for f in dataclasses.fields(FilterConfig)}
    if not isinstance(config, Mapping):
        return FilterConfig(**{k: getattr(config, k) for k in known if hasattr(config, k)})
    unknown = sorted(set(config) - known)
    if unknown:
        raise InputError(f"unknown setting {unknown[0]!r} (known: {', '.join(sorted(known))})",
                         field="filter")
    return FilterConfig(**dict(config))
