"""Each trial's conditions, drawn from its seed alone: trial ``i`` of a campaign flies on seed
``seed + i`` under the same conditions on any machine, in any order, on any engine."""

from __future__ import annotations

import math

import numpy as np

from vlcli.campaign.spec import CONDITIONS, CampaignSpec, Condition


def draw(cond: Condition, rng: np.random.Generator) -> float | None:
    """One number for ``cond``; every kind takes exactly one draw from ``rng``."""
    if cond.kind == "range":
        return float(rng.uniform(*cond.values))
    u = rng.random()
    if cond.kind == "choice":
        return cond.values[min(int(u * len(cond.values)), len(cond.values) - 1)]
    return cond.values[0] if cond.kind == "fixed" else None


def trial_conditions(spec: CampaignSpec, trial: int, start_ne_m=(0.0, 0.0)) -> dict:
    """Trial ``trial``'s conditions as the row shows them (the option's units)."""
    seed = spec.seed + trial
    rng = np.random.default_rng([seed, 2026])
    values: dict = {"trial": trial, "seed": seed}
    for name in CONDITIONS:
        cond = spec.condition(name)
        if name == "offset_m":
            # uniform over the ring's area: r from the squared radii
            lo, hi = cond.bounds()
            if cond.kind == "range":
                values[name] = math.sqrt(lo * lo + (hi * hi - lo * lo) * rng.random())
            else:
                values[name] = draw(cond, rng)
            bearing = float(rng.uniform(0, 2 * math.pi))
            values["bearing_deg"] = math.degrees(bearing)
            values["pad_north_m"] = start_ne_m[0] + values[name] * math.cos(bearing)
            values["pad_east_m"] = start_ne_m[1] + values[name] * math.sin(bearing)
        else:
            values[name] = draw(cond, rng)
    values["world"] = "ideal"
    if spec.world == "real":
        world = real_world(seed)
        values["world"] = world_label(world)
    return values


def scenario_overrides(spec: CampaignSpec, values: dict) -> dict:
    """The scenario fields a trial's conditions set (dotted keys)."""
    out = {"seed": values["seed"], "pad.north_m": values["pad_north_m"],
           "pad.east_m": values["pad_east_m"]}
    for name, c in CONDITIONS.items():
        if c.key is not None and values.get(name) is not None:
            out[c.key] = values[name] * c.to_field
    if spec.world == "real":
        out.update(real_world(values["seed"]))
    return out


def real_world(seed: int) -> dict:
    """The imperfect world of one trial (docs/synth.md): sun (shadow, glare) or, one trial in
    three, dusk."""
    rng = np.random.default_rng([seed, 17])
    world = {"real_world.enabled": True,
             "real_world.sun_elevation_deg": float(rng.uniform(35, 80)),
             "real_world.sun_azimuth_deg": float(rng.uniform(0, 360))}
    if rng.uniform() < 1 / 3:
        world.update({"real_world.light_level": float(rng.uniform(0.03, 0.3)),
                      "real_world.shadow_depth": 0.0, "real_world.glare_level": 0.0})
    else:
        world["real_world.glare_level"] = float(rng.uniform(30, 90))
    return world


def world_label(overrides: dict) -> str:
    if not overrides.get("real_world.enabled"):
        return "ideal"
    light = overrides.get("real_world.light_level")
    return f"dusk {light:.2f}" if light is not None else "sun"
