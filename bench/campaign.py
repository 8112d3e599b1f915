"""``vl campaign``'s engines: trials per hour with 1 and 2 workers on the local process pool and
on a Dask LocalCluster, and the scheduling overhead per trial as a share of a trial's time.

The baseline, measured in the same run: the same trials flown one after another in this
process (``run_trial``, no engine), whose summed time is the work. For each engine, the clock
runs from the first trial handed over to the last row written (the engine's start-up, timed
apart, and the report after are left out):

- trials per hour = trials / that wall time;
- parallel efficiency = the baseline's work / (workers x wall time) (1.0: no time lost);
- overhead per trial = (workers x wall time - the trials' own time on the workers) / trials,
  as a share of a trial's mean time: what handing a trial over, pickling it, returning and
  writing its row costs.

``--size tiny`` (default) flies the test suite's trials (1 m up, 320x180 at 5 Hz, ~2-3 s a
flight), ``--size full`` ``vl campaign``'s defaults (3-8 m up, 1280x720, ~15-30 s a flight).
Run: ``python bench/campaign.py --trials 16 --size full`` (docs/performance.md).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from vlcli.campaign.engines import DaskEngine, LocalPool
from vlcli.campaign.run import prepare, run_campaign, task
from vlcli.campaign.spec import spec_from
from vlcli.campaign.trial import run_trial

TINY = {"start_height_m": "1", "offset_m": "0..0.3", "wind_mps": "0..2", "gust_mps": "0..0.5",
        "sets": ["camera.width_px=320", "camera.height_px=180", "camera.rate_hz=5",
                 "vehicle.land_speed_mps=1.0", "vehicle.ekf_ready_s=1"]}


def serial(spec) -> list[float]:
    """Each trial's time flown in this process, one after another."""
    prepared = prepare(spec)
    run_trial(task(spec, prepared, 0))  # warm: imports and first renders, as a worker's are
    times = []
    for t in range(spec.trials):
        start = time.perf_counter()
        run_trial(task(spec, prepared, t))
        times.append(time.perf_counter() - start)
    return times


def engine_run(spec, make, workers: int, out: Path) -> dict:
    start = time.perf_counter()
    engine = make(workers)
    startup_s = time.perf_counter() - start
    # warm each worker (imports), as the baseline's first flight warmed this process
    list(engine.map_unordered(run_trial, [task(spec, prepare(spec), 0)] * workers))
    marks = {}

    def progress(p):
        if p.phase == "trials":
            marks.setdefault("first", time.perf_counter())
            marks["last"] = time.perf_counter()

    run_campaign(spec, out, lambda: engine, logs=False, progress=progress)
    from vlcli.campaign.store import read_rows

    rows = read_rows(out / "rows.csv")
    return {"wall_s": marks["last"] - marks["first"], "startup_s": startup_s,
            "trial_s": [r["wall_s"] for r in rows], "workers": workers, "name": engine.name}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--size", choices=("tiny", "full"), default="tiny")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    spec = spec_from({"trials": args.trials, "seed": args.seed,
                      **(TINY if args.size == "tiny" else {})})
    print(f"{args.trials} trials ({args.size}), seeds {args.seed}-{args.seed + args.trials - 1}",
          flush=True)
    base = serial(spec)
    work = sum(base)
    print(f"baseline, in this process one after another: {work:.1f} s, "
          f"{statistics.mean(base):.2f} s a trial, {3600 * len(base) / work:.0f} trials/h",
          flush=True)
    engines = (("local pool", LocalPool), ("Dask LocalCluster",
                                           lambda n: DaskEngine(n_workers=n)))
    print(f"{'engine':18s} {'workers':>7s} {'start s':>8s} {'wall s':>7s} {'trials/h':>9s} "
          f"{'efficiency':>10s} {'overhead/trial':>15s}")
    with tempfile.TemporaryDirectory(prefix="vl-bench-campaign-") as tmp:
        for label, make in engines:
            for workers in (1, 2):
                r = engine_run(spec, make, workers, Path(tmp) / f"{label}-{workers}".replace(" ", "_"))
                trial_s = statistics.mean(r["trial_s"])
                overhead_s = (workers * r["wall_s"] - sum(r["trial_s"])) / args.trials
                print(f"{label:18s} {workers:7d} {r['startup_s']:8.1f} {r['wall_s']:7.1f} "
                      f"{3600 * args.trials / r['wall_s']:9.0f} "
                      f"{work / (workers * r['wall_s']):10.2f} "
                      f"{overhead_s:6.3f} s {100 * overhead_s / trial_s:5.1f} %", flush=True)


if __name__ == "__main__":
    main()
