"""A campaign as the user describes it (options or a campaign YAML): the conditions to draw,
each a number, a range ``LO..HI`` or a list ``A,B,C``, and the fixed choices; checked whole
before anything flies."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vlcli.errors import InputError, check_number
from vlcli.land import MAX_HEIGHT_M
from vlcli.sim.options import check_option


@dataclass(frozen=True)
class Condition:
    """``kind``: ``fixed`` (``values[0]``), ``range`` (uniform in ``values[0]..values[1]``),
    ``choice`` (one of ``values``, equally likely) or ``unset`` (the scenario's own value)."""

    kind: str
    values: tuple[float, ...] = ()

    def text(self) -> str:
        """As typed (and read back exactly: campaign.json keeps it)."""
        if self.kind == "unset":
            return "(scenario)"
        if self.kind == "range":
            return f"{_num(self.values[0])}..{_num(self.values[1])}"
        return ",".join(_num(v) for v in self.values)

    def bounds(self) -> tuple[float, float] | None:
        return None if self.kind == "unset" else (min(self.values), max(self.values))

    def varies(self) -> bool:
        return self.kind in ("range", "choice") and len(set(self.values)) > 1


UNSET = Condition("unset")


def _num(value: float) -> str:
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


@dataclass(frozen=True)
class ConditionSpec:
    """One drawable condition: its option, the scenario field it sets (``None``: vl's own
    handling), the factor from the option's unit to the field's, its default, its bounds
    when no scenario field bounds it."""

    option: str
    key: str | None
    to_field: float
    default: Condition
    lo: float | None = None
    hi: float | None = None
    help: str = ""


def _range(lo: float, hi: float) -> Condition:
    return Condition("range", (lo, hi))


# In draw order: each trial draws one uniform number per condition in this order (a fixed one
# too), so a trial's conditions do not move when another condition changes kind. The first six
# are bench/land.py's trials, drawn as it always drew them.
CONDITIONS: dict[str, ConditionSpec] = {
    "offset_m": ConditionSpec("--offset-m", None, 1.0, _range(0.0, 2.0), 0.0, 100.0,
                              "the pad's distance from the take-off point, m (uniform over the "
                              "ring, at a random bearing)"),
    "wind_mps": ConditionSpec("--wind-mps", "wind.speed_mps", 1.0, _range(0.0, 5.0),
                              help="steady wind, m/s"),
    "wind_from_deg": ConditionSpec("--wind-from-deg", "wind.from_deg", 1.0, _range(0.0, 360.0),
                                   help="where the wind blows from, compass degrees"),
    "gust_mps": ConditionSpec("--gust-mps", "wind.gust_mps", 1.0, _range(0.0, 1.5),
                              help="gusts (turbulence) standard deviation, m/s"),
    "start_height_m": ConditionSpec("--start-height-m", None, 1.0, _range(3.0, 8.0), 0.0,
                                    MAX_HEIGHT_M, "take-off height, m"),
    "latency_ms": ConditionSpec("--latency-ms", "faults.latency_s", 1e-3, UNSET,
                                help="link latency each way, ms"),
    "packet_loss_percent": ConditionSpec("--packet-loss-percent", "faults.packet_loss", 1e-2,
                                         UNSET, help="packets lost each way, percent"),
    "noise_sigma": ConditionSpec("--noise-sigma", "camera.noise_sigma", 1.0, UNSET,
                                 help="camera read noise, grey levels"),
    "blur_px": ConditionSpec("--blur-px", "camera.blur_sigma_px", 1.0, UNSET,
                             help="lens softness, Gaussian sigma, pixels"),
    "exposure": ConditionSpec("--exposure", "camera.exposure_gain", 1.0, UNSET,
                              help="gain on the light (0.5: a stop under)"),
    "motion_blur_ms": ConditionSpec("--motion-blur-ms", "camera.exposure_s", 1e-3, UNSET,
                                    help="shutter open time (motion blur), ms"),
}
WORLDS = ("ideal", "real")
BASELINES = ("none", "truth")


def parse_condition(value: Any, option: str) -> Condition:
    """A number, ``"LO..HI"``, ``"A,B,C"`` (or from YAML: a list, or ``{min: LO, max: HI}``)."""
    if isinstance(value, Condition):
        return value
    if isinstance(value, dict):
        if set(value) != {"min", "max"}:
            raise InputError(f"{value!r}: a range is {{min: LO, max: HI}}", field=option)
        return _checked("range", [value["min"], value["max"]], option)
    if isinstance(value, (list, tuple)):
        if not value:
            raise InputError("an empty list", field=option)
        return _checked("choice", list(value), option)
    if isinstance(value, str):
        text = value.strip()
        if ".." in text:
            lo, _, hi = text.partition("..")
            return _checked("range", [lo, hi], option, text)
        if "," in text:
            return _checked("choice", text.split(","), option, text)
        return _checked("fixed", [text], option, text)
    return _checked("fixed", [value], option)


def _checked(kind: str, raw: list, option: str, text: str | None = None) -> Condition:
    values = []
    for item in raw:
        try:
            if isinstance(item, bool):
                raise ValueError
            number = float(item)
        except (TypeError, ValueError):
            raise InputError(f"{text or item!r}: {item!r} is not a number (a number, LO..HI "
                             "or A,B,C)", field=option) from None
        check_number(number, field=option)
        values.append(number)
    if kind == "range" and values[0] > values[1]:
        raise InputError(f"{text or raw!r}: the range's low end is above its high end",
                         field=option)
    return Condition(kind, tuple(values))


@dataclass(frozen=True)
class CampaignSpec:
    """Everything a campaign flies: ``trials`` trials, trial ``i`` on seed ``seed + i``."""

    trials: int = 20
    seed: int = 1
    conditions: dict[str, Condition] = dataclasses.field(default_factory=dict)
    baseline: str = "none"
    world: str = "ideal"
    scenario: str | None = None
    sets: tuple[str, ...] = ()
    camera: str | None = None
    pad: str = "aruco-8"
    mount: str | None = None
    strategy: str = "precland"
    autopilot: str = "ardupilot"
    detector: str = "aruco"
    estimator: str = "joint"
    filter: str = "none"
    miss_m: float = 0.10
    keep_worst: int = 3

    def condition(self, name: str) -> Condition:
        return self.conditions.get(name, CONDITIONS[name].default)

    def to_json(self) -> dict:
        data = dataclasses.asdict(self)
        data["conditions"] = {name: self.condition(name).text() for name in CONDITIONS}
        data["sets"] = list(self.sets)
        return data


FIELDS = {f.name for f in dataclasses.fields(CampaignSpec)} - {"conditions"}


def spec_from(given: dict[str, Any], *, source: str | None = None) -> CampaignSpec:
    """A campaign from option or YAML values (``None``: not given); each value checked."""
    unknown = set(given) - FIELDS - set(CONDITIONS)
    if unknown:
        raise InputError(f"unknown keys {', '.join(sorted(unknown))} (known: "
                         f"{', '.join(sorted(FIELDS | set(CONDITIONS)))})", source=source)
    values = {k: v for k, v in given.items() if k in FIELDS and v is not None}
    conditions = {}  # every condition, its default when not given (the unset left out)
    for name, spec in CONDITIONS.items():
        if given.get(name) is None:
            if spec.default.kind != "unset":
                conditions[name] = spec.default
            continue
        where = spec.option if source is None else name
        try:
            cond = parse_condition(given[name], where)
        except InputError as exc:
            raise InputError(str(exc), source=source) from None
        _check_bounds(name, cond, where, source)
        conditions[name] = cond
    spec = CampaignSpec(conditions=conditions, **_typed(values, source))
    for name, flag in (("baseline", BASELINES), ("world", WORLDS)):
        if getattr(spec, name) not in flag:
            raise InputError(f"{getattr(spec, name)!r} is not {' or '.join(flag)}",
                             source=source, field=_where(name, source))
    return spec


def _where(name: str, source: str | None) -> str:
    return name if source is not None else "--" + name.replace("_", "-")


def _typed(values: dict[str, Any], source: str | None) -> dict[str, Any]:
    out = dict(values)
    for name, lo, hi in (("trials", 1, 1_000_000), ("seed", 0, 2 ** 32 - 1),
                         ("keep_worst", 0, 10_000)):
        if name in out:
            value = out[name]
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputError(f"{value!r} is not a whole number", source=source,
                                 field=_where(name, source))
            check_number(value, field=_where(name, source), lo=lo, hi=hi, source=source)
    if "seed" in out and "trials" in out and out["seed"] + out["trials"] - 1 > 2 ** 32 - 1:
        raise InputError("seed + trials runs past the largest seed (2**32 - 1)",
                         source=source, field=_where("seed", source))
    if "miss_m" in out:
        check_number(out["miss_m"], field=_where("miss_m", source), lo=0, hi=100, above=True,
                     source=source)
    if "sets" in out:
        sets = out["sets"]
        if isinstance(sets, dict):
            sets = [f"{k}={v}" for k, v in sets.items()]
        if isinstance(sets, str) or not all(isinstance(s, str) for s in sets):
            raise InputError(f"{sets!r}: a list of SECTION.FIELD=VALUE", source=source,
                             field=_where("sets", source))
        out["sets"] = tuple(sets)
    for name in ("scenario", "camera", "pad", "mount", "strategy", "autopilot", "detector",
                 "estimator", "filter", "baseline", "world"):
        if name in out and not isinstance(out[name], str):
            raise InputError(f"{out[name]!r} is not a string", source=source,
                             field=_where(name, source))
    return out


def _check_bounds(name: str, cond: Condition, where: str, source: str | None) -> None:
    spec = CONDITIONS[name]
    for value in cond.values:
        if spec.key is not None:
            try:
                check_option(where, value, spec.key, spec.to_field)
            except InputError as exc:
                raise InputError(str(exc), source=source) from None
        else:
            check_number(value, field=where, lo=spec.lo, hi=spec.hi,
                         above=name == "start_height_m", source=source)


def load_campaign_file(path: str | Path) -> dict[str, Any]:
    """A campaign YAML's keys (``scenario`` made relative to the file's folder)."""
    from vlcli.yaml_file import load_yaml_file

    data = load_yaml_file(path) or {}
    if not isinstance(data, dict):
        raise InputError("a campaign file is a mapping (trials, seed, conditions...)",
                         source=str(path))
    data = dict(data)
    conditions = data.pop("conditions", None) or {}
    if not isinstance(conditions, dict):
        raise InputError("conditions: a mapping of condition to value, LO..HI or a list",
                         source=str(path))
    if "set" in data:
        data["sets"] = data.pop("set")
    overlap = set(conditions) & set(data)
    if overlap:
        raise InputError(f"{', '.join(sorted(overlap))} given twice", source=str(path))
    data.update(conditions)
    for name in ("scenario", "camera", "pad"):
        value = data.get(name)
        if isinstance(value, str) and not Path(value).is_absolute():
            beside = Path(path).parent / value
            if beside.exists():
                data[name] = str(beside)
    return data
