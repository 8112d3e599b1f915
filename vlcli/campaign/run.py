"""A campaign from start to report: checked whole, trials handed to the engine, each row
written as it arrives, then the logs of the failed and worst trials (flown again, recorded:
a trial's result depends only on its seed and conditions), the summary, plots and report.
Ctrl-C keeps every row that finished and still writes the summary and report of those."""

from __future__ import annotations

import dataclasses
import io
import json
import signal
import tarfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from vlcli.atomic import atomic_write
from vlcli.campaign import plots, report
from vlcli.campaign.draw import scenario_overrides, trial_conditions
from vlcli.campaign.engines import Engine
from vlcli.campaign.spec import CONDITIONS, CampaignSpec, load_campaign_file, spec_from
from vlcli.campaign.store import RowStore
from vlcli.campaign.summary import failed, failure_bins, summarize, worst
from vlcli.campaign.trial import Task, fly_logged, run_trial
from vlcli.errors import InputError
from vlcli.land.interrupt import Interrupted

SPEC_FILE = "campaign.json"


@dataclass(frozen=True)
class Progress:
    phase: str  # "trials" or "logs"
    done: int
    total: int
    failed: int = 0


@dataclass(frozen=True)
class Prepared:
    """What every trial shares, checked: the scenario's fixed fields and the flight's."""

    overrides: dict
    start_ne_m: tuple[float, float]
    controller_config: dict


def prepare(spec: CampaignSpec) -> Prepared:
    """Every choice checked (one InputError naming the option) before anything flies."""
    from vlcli import plugins
    from vlcli.land.request import parse_mount
    from vlcli.land.strategy import controller_config
    from vlcli.sim.options import scenario_from_options
    from vlcli.sim.scenario import parse_set_option

    if spec.autopilot not in ("ardupilot", "px4"):
        raise InputError(f"{spec.autopilot!r} is not ardupilot or px4", field="--autopilot")
    registry = plugins.registry()
    for hook, name, flag in (("detectors", spec.detector, "--detector"),
                             ("estimators", spec.estimator, "--estimator"),
                             ("filters", spec.filter, "--filter"),
                             ("controllers", spec.strategy, "--strategy")):
        registry.get(hook, name, option=flag)
    config = controller_config(spec.strategy)
    overrides = dict(parse_set_option(text) for text in spec.sets)
    drawn = {c.key: c.option for name, c in CONDITIONS.items()
             if c.key is not None and spec.condition(name).kind != "unset"}
    drawn.update({"pad.north_m": "--offset-m", "pad.east_m": "--offset-m", "seed": "--seed"})
    for key in overrides:
        if key in drawn:
            raise InputError(f"{key} is a condition each trial draws: give {drawn[key]} "
                             "(a number fixes it)", field="--set")
    overrides["pad.name"] = spec.pad
    overrides["vehicle.autopilot"] = spec.autopilot
    if spec.camera is not None:
        from vlcli.camera.file import load_camera

        try:
            load_camera(spec.camera)
        except InputError as exc:
            raise InputError(str(exc), field="--camera") from None
        path = Path(spec.camera)
        overrides["camera.model"] = str(path.resolve()) if path.exists() else spec.camera
    if spec.mount is not None:
        m = parse_mount(spec.mount)
        overrides.update({f"camera.{k}": getattr(m, k) for k in (
            "roll_deg", "pitch_deg", "yaw_deg", "forward_m", "right_m", "down_m")})
    from vlcli.pad.resolve import resolve_pad

    try:
        resolve_pad(spec.pad)
    except InputError as exc:
        raise InputError(str(exc), field="--pad") from None
    if Path(spec.pad).exists():
        overrides["pad.name"] = str(Path(spec.pad).resolve())
    base = scenario_from_options(spec.scenario, {}, [], pad=None)
    prepared = Prepared(overrides, (base.start.north_m, base.start.east_m), config)
    task(spec, prepared, 0)  # the first trial's scenario: the fields' own checks
    return prepared


def task(spec: CampaignSpec, prepared: Prepared, trial: int, *, record: bool = False) -> Task:
    from vlcli.sim.scenario import load_scenario

    values = trial_conditions(spec, trial, prepared.start_ne_m)
    scenario = load_scenario(spec.scenario, {**prepared.overrides,
                                             **scenario_overrides(spec, values)})
    config = {}
    if record:
        config = {"sim": True, "device": None, "source": "sim", "camera": spec.camera,
                  "pad": spec.pad, "mount": spec.mount, "detector": spec.detector,
                  "estimator": spec.estimator, "filter": spec.filter,
                  "strategy": spec.strategy, "autopilot": spec.autopilot,
                  "campaign": {"trial": trial, "seed": values["seed"]},
                  "scenario": dataclasses.asdict(scenario)}
    return Task(trial, values, scenario, values["start_height_m"], detector=spec.detector,
                estimator=spec.estimator, filter=spec.filter, strategy=spec.strategy,
                controller_config=prepared.controller_config,
                baseline=spec.baseline == "truth", config=config)


def campaign_spec(file: Path | None, given: dict, *, resume: Path | None = None
                  ) -> CampaignSpec:
    """The campaign the command describes: the file's, then the options given (``None``: not
    given); with ``resume`` the directory's own (only ``trials`` may be given, to grow it)."""
    given = {k: v for k, v in given.items() if v is not None and v != [] and v != ()}
    if resume is not None:
        extra = sorted(set(given) - {"trials"}) + (["CAMPAIGN"] if file is not None else [])
        if extra:
            raise InputError(f"--resume flies the campaign DIR holds: leave out "
                             f"{', '.join(extra)}", field="--resume")
        return read_spec(resume, given.get("trials"))
    data = {}
    if file is not None:
        data = load_campaign_file(file)
        spec_from(data, source=str(file))  # its problems named as the file's
    spec_from(given)  # the options' problems named as options
    return spec_from({**data, **given})


def default_out() -> Path:
    from vlcli.land.recorder import default_log_dir

    return default_log_dir("campaigns")


def start_dir(out: Path, spec: CampaignSpec) -> None:
    """A new campaign directory with the campaign in it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create: {exc.strerror}", source=str(out)) from None
    write_spec(out, spec)


def write_spec(out: Path, spec: CampaignSpec) -> None:
    from vlcli import __version__

    data = {"format": "vl-campaign", "version": 1, "vl": __version__, "campaign": spec.to_json()}
    atomic_write(out / SPEC_FILE, lambda p: p.write_text(json.dumps(data, indent=1) + "\n"))


def read_spec(out: Path, trials: int | None = None) -> CampaignSpec:
    """``--resume DIR``: the campaign DIR holds (``trials`` may grow it)."""
    path = out / SPEC_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        given = dict(data["campaign"])
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(f"not a campaign directory (no readable {SPEC_FILE})",
                         source=str(out)) from None
    given.update(given.pop("conditions", {}))
    given = {k: (None if v == "(scenario)" else v) for k, v in given.items()}
    spec = spec_from(given, source=str(path))
    if trials is not None:
        if trials < spec.trials:
            raise InputError(f"{trials} is fewer than the campaign's {spec.trials} trials",
                             field="--trials")
        spec = dataclasses.replace(spec, trials=trials)
    return spec


def run_campaign(spec: CampaignSpec, out: Path, start_engine: Callable[[], Engine], *,
                 resume: bool = False, logs: bool = True,
                 progress: Callable[[Progress], None] | None = None) -> dict:
    """Flies what ``out`` is missing of ``spec`` on the engine ``start_engine()`` starts
    (after every check: a refused campaign writes nothing); the summary (as ``--json`` prints
    it)."""
    progress = progress or (lambda p: None)
    started = time.perf_counter()
    interrupted = False
    prepared = prepare(spec)
    if not resume and out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError("already holds files: give a new --out, or --resume it",
                         source=str(out))
    engine = start_engine()
    try:
        if resume:
            write_spec(out, spec)
        else:
            start_dir(out, spec)
        store = RowStore(out, resume=resume)
        try:
            todo = [t for t in range(spec.trials) if t not in store.rows]
            fails = sum(failed(r, spec.miss_m) for r in store.rows.values())
            progress(Progress("trials", len(store.rows), spec.trials, fails))
            tasks = (task(spec, prepared, t) for t in todo)
            try:
                for item, row, error in engine.map_unordered(run_trial, tasks):
                    if row is None:  # lost on the engine (e.g. its worker died too often)
                        row = {**item.conditions, "error": f"engine: {error}"}
                    if store.add(row):
                        fails += failed(row, spec.miss_m)
                        progress(Progress("trials", len(store.rows), spec.trials, fails))
                if logs:
                    kept = _keep_logs(spec, prepared, store.sorted_rows(), out, engine, progress)
            except KeyboardInterrupt:
                interrupted = True
        finally:
            store.close()
    finally:
        engine.close()
    if interrupted or not logs:
        kept = _logs_on_disk(out, store.sorted_rows(), spec)
    summary = write_outputs(spec, out, store.sorted_rows(), kept, engine.name,
                            time.perf_counter() - started)
    if interrupted:
        raise Interrupted(signal.SIGINT, f"stopped (SIGINT) with {summary['flown']} of "
                          f"{spec.trials} trials flown; they are in {out}; "
                          f"vl campaign --resume {out} flies the rest")
    return summary


def _keep_logs(spec, prepared, rows, out: Path, engine: Engine, progress) -> list[dict]:
    """The failed and worst trials flown again, recorded, into ``logs/trial-NNNNN``."""
    by_trial = {r["trial"]: r for r in rows}
    wanted = worst(rows, spec)
    missing = [t for t in wanted if not _log_dir(out, t).exists()]
    progress(Progress("logs", len(wanted) - len(missing), len(wanted)))
    done = len(wanted) - len(missing)
    tasks = (task(spec, prepared, t, record=True) for t in missing)
    for item, result, error in engine.map_unordered(fly_logged, tasks):
        if result is not None:
            trial, figures, tar = result
            _unpack(tar, _log_dir(out, trial))
            reflown = {"touchdown_error_m": figures.get("touchdown_error_m"),
                       "landed": figures.get("landed")}
            atomic_write(_log_dir(out, trial) / "campaign_trial.json", lambda p: p.write_text(
                json.dumps({"row": by_trial[trial], "reflown": reflown}, default=str) + "\n"))
        done += 1
        progress(Progress("logs", done, len(wanted)))
    return _logs_on_disk(out, rows, spec)


def _log_dir(out: Path, trial: int) -> Path:
    return out / "logs" / f"trial-{trial:05d}"


def _unpack(data: bytes, folder: Path) -> None:
    tmp = folder.with_name(folder.name + ".partial")
    tmp.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        if hasattr(tarfile, "data_filter"):
            tar.extractall(tmp, filter="data")
        else:  # Python < 3.11.4: the members are ours (the recorder's files)
            tar.extractall(tmp)
    tmp.rename(folder)


def _logs_on_disk(out: Path, rows: list[dict], spec: CampaignSpec) -> list[dict]:
    found = []
    for row in rows:
        folder = _log_dir(out, row["trial"])
        if folder.exists():
            why = ("raised" if row.get("error") else "not landed" if not row.get("landed")
                   else "missed" if failed(row, spec.miss_m) else "among the worst")
            found.append({"trial": row["trial"], "seed": row["seed"], "why": why,
                          "touchdown_error_m": row.get("touchdown_error_m"),
                          "outcome": row.get("outcome") or row.get("error"),
                          "path": str(folder.relative_to(out))})
    return found


def write_outputs(spec: CampaignSpec, out: Path, rows: list[dict], logs: list[dict],
                  engine: str, wall_s: float) -> dict:
    summary = summarize(spec, rows)
    bins = failure_bins(spec, rows)
    figures = plots.write_plots(out / "plots", rows, spec.miss_m)
    report.write_report(out / "report.html", spec, summary, bins, figures, logs)
    summary.update({"out": str(out), "engine": engine, "wall_s": round(wall_s, 1),
                    "logs": [log["path"] for log in logs]})
    full = {**summary, "failure_bins": bins}
    atomic_write(out / "summary.json",
                 lambda p: p.write_text(json.dumps(full, indent=1) + "\n", encoding="utf-8"))
    return summary
