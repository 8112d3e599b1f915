"""Landing on a moving pad (issue 22): seeded trials for each pad speed, straight and circling,
in wind 0-5 m/s (gusts a fifth of it), for each strategy, each flown through the camera and
truth-fed on the same seed; then the heaving deck, and the vertical speed at contact.

Each trial: the vehicle takes off 5 m (vl land --sim) above a pad 0-1 m away, which drives off
at ``pad.motion.start_s`` 14 s (the landing begun, ArduPilot's target filter initialised),
speeding up at 1 m/s2 to its speed on a random course (circle: radius 15 m, either way). ArduPilot's precision
landing is told the target moves (PLND_OPTIONS 1; PX4's LTEST_MODE stays 0, moving). The deck:
a boat at 0-1 m/s heaving 0.3-0.5 m, rolling 3-5 and pitching 2-3 degrees with a 6-8 s swell.

Printed per motion, speed and strategy: landed, on the pad and within 10 cm of its centre at
first contact (``touchdown_error_m``, against the pad where it was then), camera and truth-fed;
for the deck the largest vertical speed relative to the deck at contact. The trials are
``vlcli.campaign.trial``'s (:func:`run_trial` with the baseline), on a process pool; the
camera flights with the ``kf`` filter (``--filter``), the truth-fed ones given the pad's true
velocity (vlcli.land.truth), so servo chases in both.
Run: ``python bench/moving_pad.py --trials 2`` (``--camera-px 640x360`` for a quick look,
``--jobs 2`` flies two at once). A subset: ``--strategies servo --speeds 2,4.2 --kinds
straight,circle`` (``--no-deck`` leaves the deck out, ``--deck`` flies it alone), ``--seeds
1-20`` (or ``3,7,9``); then the issue's targets as rates with their counts, and with
``--json`` one last line holding the rows' summary (per cell and per target).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from vlcli.campaign.trial import Task, run_trial
from vlcli.sim.scenario import load_scenario

SPEEDS_MPS = (0.5, 1.0, 2.0, 4.2)
KINDS = ("straight", "circle")
STRATEGIES = ("precland", "servo")
START_S = 14.0
HEIGHT_M = 5.0


def conditions(kind: str, speed: float, strategy: str, autopilot: str, seed: int) -> dict:
    rng = np.random.default_rng([seed, 22])
    wind = float(rng.uniform(0, 5))
    off, bearing = float(rng.uniform(0, 1)), float(rng.uniform(0, 2 * np.pi))
    return {"kind": kind, "speed_mps": speed, "strategy": strategy, "autopilot": autopilot,
            "seed": seed, "wind_mps": round(wind, 2), "wind_from_deg": round(float(
                rng.uniform(0, 360)), 1), "course_deg": round(float(rng.uniform(0, 360)), 1),
            "clockwise": bool(rng.random() < 0.5),
            "pad_north_m": round(float(off * np.cos(bearing)), 3),
            "pad_east_m": round(float(off * np.sin(bearing)), 3),
            "heave_m": round(float(rng.uniform(0.3, 0.5)), 2),
            "roll_deg": round(float(rng.uniform(3, 5)), 1),
            "pitch_deg": round(float(rng.uniform(2, 3)), 1),
            "period_s": round(float(rng.uniform(6, 8)), 1)}


def scenario(c: dict, camera_px: str | None):
    world = {"seed": c["seed"], "vehicle.autopilot": c["autopilot"],
             "vehicle.ekf_ready_s": 5.0, "vehicle.plnd_options": 1,
             "pad.north_m": c["pad_north_m"], "pad.east_m": c["pad_east_m"],
             "wind.speed_mps": c["wind_mps"], "wind.from_deg": c["wind_from_deg"],
             "wind.gust_mps": c["wind_mps"] / 5, "pad.motion.kind": c["kind"],
             "pad.motion.speed_mps": c["speed_mps"], "pad.motion.course_deg": c["course_deg"],
             "pad.motion.start_s": START_S, "pad.motion.accel_mps2": 1.0}
    if c["kind"] == "circle":
        world.update({"pad.motion.radius_m": 15.0, "pad.motion.clockwise": c["clockwise"]})
    if c["kind"] == "deck":
        world.update({f"pad.motion.{k}": c[k] for k in ("heave_m", "roll_deg", "pitch_deg",
                                                        "period_s")})
    if camera_px:
        w, h = (int(x) for x in camera_px.lower().split("x"))
        world.update({"camera.width_px": w, "camera.height_px": h})
    return load_scenario(None, world)


def task(i: int, c: dict, camera_px: str | None, filter: str = "kf") -> Task:
    # kf: the only filter that estimates the pad's velocity, without which servo does not
    # chase (docs/land.md, "Moving pad"); precland too, so both strategies see the same target
    # (its search after a loss follows the pad's estimated path)
    return Task(i, c, scenario(c, camera_px), HEIGHT_M, filter=filter, strategy=c["strategy"],
                baseline=True)


def _one(t: Task) -> dict:
    import cv2

    cv2.setNumThreads(1)
    return run_trial(t)


def share(rows: list[dict], test) -> str:
    n = sum(1 for r in rows if test(r))
    return f"{n}/{len(rows)} ({100 * n / max(1, len(rows)):.0f} %)"


def report(rows: list[dict]) -> None:
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["kind"], r["speed_mps"], r["strategy"], r["autopilot"]),
                          []).append(r)
    print("| motion | speed (m/s) | strategy | autopilot | flight | landed | on pad | "
          "within 10 cm | max contact (m/s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (kind, speed, strategy, autopilot), group in sorted(groups.items()):
        for label, p in (("camera", ""), ("truth-fed", "baseline_")):
            contact = [r[p + "contact_speed_mps"] for r in group
                       if r.get(p + "contact_speed_mps") is not None]
            print(f"| {kind} | {speed:g} | {strategy} | {autopilot} | {label} | "
                  f"{share(group, lambda r: r[p + 'landed'])} | "
                  f"{share(group, lambda r: bool(r[p + 'on_pad']))} | "
                  f"{share(group, lambda r: (r[p + 'touchdown_error_m'] or 9) <= 0.10)} | "
                  f"{max(contact) if contact else '-'} |")


# the issue's targets: (name, the cells' test, the trial's test for a flight prefix)
TARGETS = (
    ("2 m/s (straight and circle): within 10 cm",
     lambda r: r["kind"] in KINDS and r["speed_mps"] == 2.0,
     lambda r, p: (r[p + "touchdown_error_m"] if r[p + "touchdown_error_m"] is not None
                   else 9) <= 0.10),
    ("4.2 m/s (straight and circle): on the pad",
     lambda r: r["kind"] in KINDS and r["speed_mps"] == 4.2,
     lambda r, p: bool(r[p + "on_pad"])),
    ("deck: contact under 1 m/s",
     lambda r: r["kind"] == "deck",
     lambda r, p: r[p + "landed"] and r[p + "contact_speed_mps"] is not None
     and abs(r[p + "contact_speed_mps"]) <= 1.0),
)


def flights(baseline: bool) -> tuple[tuple[str, str], ...]:
    return (("camera", ""),) + ((("truth-fed", "baseline_"),) if baseline else ())


def no_takeoff(r: dict, p: str) -> bool:
    """The flight never got to land: the take-off did not reach its height (a deck heaving
    under a vehicle taking off in strong wind), vl gave the vehicle back before the landing."""
    return str(r.get(p + "outcome") or "").startswith("the vehicle did not reach")


def targets(rows: list[dict], baseline: bool = True) -> list[dict]:
    """Per target, strategy and flight: the trials that meet it out of those flown (a take-off
    that failed is no landing: counted apart)."""
    out = []
    for name, cell, test in TARGETS:
        for strategy in sorted({r["strategy"] for r in rows}):
            group = [r for r in rows if cell(r) and r["strategy"] == strategy]
            if not group:
                continue
            for label, p in flights(baseline):
                flown = [r for r in group if not no_takeoff(r, p)]
                met = [r for r in flown if test(r, p)]
                out.append({"target": name, "strategy": strategy, "flight": label,
                            "met": len(met), "trials": len(flown),
                            "seeds": sorted({r["seed"] for r in group}),
                            "missed": [f"{r['kind']} {r['speed_mps']:g} seed {r['seed']}"
                                       for r in sorted(flown, key=lambda r: (
                                           r["kind"], r["speed_mps"], r["seed"]))
                                       if not test(r, p)],
                            "no_takeoff": sorted(r["seed"] for r in group
                                                 if no_takeoff(r, p))})
    return out


def report_targets(found: list[dict]) -> None:
    print("\n| target | strategy | flight | met | rate | missed | take-off failed (seeds) |")
    print("|---|---|---|---|---|---|---|")
    for t in found:
        rate = f"{100 * t['met'] / t['trials']:.0f} %" if t["trials"] else "-"
        print(f"| {t['target']} | {t['strategy']} | {t['flight']} | {t['met']}/{t['trials']} "
              f"| {rate} | {', '.join(t['missed']) or '-'} | "
              f"{', '.join(map(str, t['no_takeoff'])) or '-'} |")


def parse_seeds(text: str) -> list[int]:
    """``1-20`` or ``3,7,9`` (or both: ``1-5,9``)."""
    seeds = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        seeds += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return seeds


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=5, help="seeds per motion, speed, strategy")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--seeds", default=None,
                    help="the seeds, e.g. 1-20 or 3,7,9 (instead of --trials/--first-seed)")
    ap.add_argument("--speeds", default=",".join(map(str, SPEEDS_MPS)))
    ap.add_argument("--kinds", default=",".join(KINDS), help="straight,circle")
    ap.add_argument("--deck", action=argparse.BooleanOptionalAction, default=None,
                    help="--deck: the deck alone; --no-deck: without it (default: with it)")
    ap.add_argument("--deck-seeds", default=None, help="the deck's seeds (default --seeds)")
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--deck-strategies", default=None,
                    help="the deck's strategies (default --strategies)")
    ap.add_argument("--autopilots", default="ardupilot")
    ap.add_argument("--camera-px", default=None, help="WxH render size (default the model's)")
    ap.add_argument("--filter", default="kf", help="the camera flights' filter (kf)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="a last line: the summary as JSON")
    ap.add_argument("--rows", default=None, help="append each trial's row here (JSON lines)")
    ap.add_argument("--from-rows", default=None,
                    help="fly nothing: the tables of the rows in this file (--rows's)")
    args = ap.parse_args()
    if args.from_rows:
        with open(args.from_rows) as f:
            rows = [json.loads(line) for line in f if line.strip()]
        report(rows)
        found = targets(rows)
        report_targets(found)
        if args.json:
            print(json.dumps({"trials": len(rows), "targets": found}, default=str))
        return
    seeds = parse_seeds(args.seeds) if args.seeds else \
        list(range(args.first_seed, args.first_seed + args.trials))
    kinds = [k for k in args.kinds.split(",") if k and k != "deck"]
    if args.deck:
        kinds = ["deck"]
    elif args.deck is None:
        kinds.append("deck")
    deck_seeds = parse_seeds(args.deck_seeds) if args.deck_seeds else seeds
    strategies = args.strategies.split(",")
    deck_strategies = args.deck_strategies.split(",") if args.deck_strategies else strategies
    cells = []
    for seed in sorted(set(seeds) | set(deck_seeds)):  # seed by seed: a cut-short run is whole
        for kind in kinds:
            if seed not in (deck_seeds if kind == "deck" else seeds):
                continue
            speeds = [0.5] if kind == "deck" else [float(s) for s in args.speeds.split(",")]
            for speed in speeds:
                for strategy in (deck_strategies if kind == "deck" else strategies):
                    for autopilot in args.autopilots.split(","):
                        cells.append(conditions(kind, speed, strategy, autopilot, seed))
    tasks = [task(i, c, args.camera_px, args.filter) for i, c in enumerate(cells)]
    flown_at = commit()  # the code the workers import now (HEAD may move during the run)
    start = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(_one, tasks):
            rows.append(row)
            if args.rows:
                with open(args.rows, "a") as f:
                    f.write(json.dumps(row, default=str) + "\n")
            print(f"{row['kind']} {row['speed_mps']:g} m/s {row['strategy']} "
                  f"{row['autopilot']} seed {row['seed']} wind {row['wind_mps']:g}: camera "
                  f"{row['touchdown_error_m']} m on_pad {row['on_pad']} contact "
                  f"{row['contact_speed_mps']} ({row['outcome']}); truth-fed "
                  f"{row['baseline_touchdown_error_m']} m on_pad {row['baseline_on_pad']} "
                  f"contact {row['baseline_contact_speed_mps']} ({row['wall_s']:.0f} s)",
                  flush=True)
    wall_s = time.perf_counter() - start
    print(f"\n{len(rows)} trials in {wall_s:.0f} s\n")
    report(rows)
    found = targets(rows)
    report_targets(found)
    if args.json:
        print(json.dumps({"commit": flown_at, "seeds": seeds, "kinds": kinds,
                          "speeds_mps": [float(s) for s in args.speeds.split(",")],
                          "strategies": strategies, "deck_seeds": deck_seeds,
                          "deck_strategies": deck_strategies,
                          "camera_px": args.camera_px, "filter": args.filter,
                          "trials": len(rows), "wall_s": round(wall_s, 1), "targets": found},
                         default=str))


if __name__ == "__main__":
    main()
