"""What one landing trial of bench/land.py costs, and where the time goes: its trials (``vl
campaign``'s core, the imperfect world, the camera flight then the truth-fed one) flown one by
one, each trial's CPU seconds (the process's: the simulator's thread included) printed with
its row.

``--against DIR`` flies the same trials at the same time with the vl of another checkout
(``DIR`` holding its ``vlcli``, e.g. ``git archive main | tar -x -C DIR``) and prints both
CPU times, their ratio, and whether every trial's row is the same bit for bit (all columns
but the wall-clock ones): a speed-up that changes no result. ``--profile`` prints the camera
flight's CPU split into the renderer's parts, the pipeline and the simulator.
Run: ``python bench/land_cost.py --trials 0,1 --against /tmp/vl-main``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

PARTS = (  # (label, file suffix, function name) of the camera flight's profile
    ("render (BodyCamera.render)", "sim/camera_source.py", "render"),
    ("  pad outlines through the warp (project_layers)", "synth/outline.py", "project_layers"),
    ("  fill and average (render._fast)", "synth/render.py", "_fast"),
    ("  vehicle's shadow (shadow_factor)", "synth/world.py", "shadow_factor"),
    ("  glare (glare)", "synth/world.py", "glare"),
    ("  camera effects (Effects.apply)", "synth/effects.py", "apply"),
    ("    of which sensor noise (add_noise)", "synth/effects.py", "add_noise"),
    ("  truth (SyntheticCamera.truth)", "synth/capture.py", "truth"),
    ("pipeline (Runner._handle_frame)", "land/runner.py", "_handle_frame"),
    ("waiting for the simulator's thread (Lockstep.advance_to)", "sim/lockstep.py", "advance_to"),
)


def spec_for(args, trials: int):
    from vlcli.campaign.spec import CampaignSpec

    return CampaignSpec(trials=trials, seed=args.first_seed, baseline="truth", world=args.world,
                        strategy=args.strategy, autopilot=args.autopilot,
                        sets=("vehicle.ekf_ready_s=5.0",), keep_worst=0)


def fly(args) -> None:
    """This process's vl: one JSON line per trial."""
    import vlcli
    from vlcli.campaign.run import prepare, task
    from vlcli.campaign.trial import TIMING, run_trial

    trials = [int(t) for t in args.trials.split(",")]
    spec = spec_for(args, max(trials) + 1)
    prepared = prepare(spec)
    for trial in trials:
        c0, w0 = time.process_time(), time.perf_counter()
        row = run_trial(task(spec, prepared, trial))
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        print(json.dumps({"vl": str(Path(vlcli.__file__).parent.parent), "trial": trial,
                          "cpu_s": cpu, "wall_s": wall,
                          "row": {k: v for k, v in row.items() if k not in TIMING}}),
              flush=True)


def profile(args) -> None:
    import cProfile
    import pstats

    from vlcli.campaign.run import prepare, task
    from vlcli.campaign.trial import _fly, _one_thread

    _one_thread()
    trial = int(args.trials.split(",")[0])
    spec = spec_for(args, trial + 1)
    t = task(spec, prepare(spec), trial)
    _fly(t, truth_fed=True, prefix="")  # the process's one-time set-up (imports, lens table)
    profiler = cProfile.Profile(time.process_time)
    c0 = time.process_time()
    profiler.enable()
    _fly(t, truth_fed=False, prefix="")
    profiler.disable()
    camera_s = time.process_time() - c0
    c0 = time.process_time()
    _fly(t, truth_fed=True, prefix="")
    truth_s = time.process_time() - c0
    stats = pstats.Stats(profiler).stats
    print(f"trial {trial}: camera flight {camera_s:.1f} s of CPU (profiled: Python-heavy parts "
          f"read high), truth-fed flight {truth_s:.1f} s (not profiled)")
    for label, suffix, name in PARTS:
        s = sum(v[3] for (path, _, fn), v in stats.items() if fn == name and path.endswith(suffix))
        print(f"  {label:60s} {s:6.1f} s {100 * s / camera_s:5.1f} %")


def against(args) -> None:
    """This checkout and ``args.against`` at once, on the same trials."""
    cmd = [sys.executable, __file__, "--fly", "--trials", args.trials, "--strategy",
           args.strategy, "--autopilot", args.autopilot, "--first-seed", str(args.first_seed),
           "--world", args.world]
    runs = {}
    for name, root in (("this", HERE), ("other", Path(args.against).resolve())):
        env = {**os.environ, "PYTHONPATH": str(root)}
        runs[name] = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)
    out = {name: [json.loads(line) for line in p.communicate()[0].splitlines()]
           for name, p in runs.items()}
    if any(p.returncode for p in runs.values()):
        raise SystemExit("error: a run failed (its messages above)")
    this, other = out["this"], out["other"]
    print(f"this: {this[0]['vl']}\nother: {other[0]['vl']}")
    print("| trial | seed | world | other CPU s | this CPU s | other / this | rows |")
    print("|---|---|---|---:|---:|---:|---|")
    for a, b in zip(other, this):
        same = "identical" if a["row"] == b["row"] else "DIFFER"
        print(f"| {a['trial']} | {a['row']['seed']} | {a['row']['world']} | {a['cpu_s']:.1f} | "
              f"{b['cpu_s']:.1f} | {a['cpu_s'] / b['cpu_s']:.2f} | {same} |")
    total_a, total_b = sum(r["cpu_s"] for r in other), sum(r["cpu_s"] for r in this)
    print(f"all: other {total_a:.1f} s, this {total_b:.1f} s of CPU, ratio {total_a / total_b:.2f}"
          f"; rows {'identical' if all(a['row'] == b['row'] for a, b in zip(other, this)) else 'DIFFER'}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", default="0,1", help="trial numbers, comma-separated")
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--strategy", default="precland")
    ap.add_argument("--autopilot", default="ardupilot")
    ap.add_argument("--world", choices=("real", "ideal"), default="real")
    ap.add_argument("--against", help="another checkout's directory: fly both, compare")
    ap.add_argument("--profile", action="store_true", help="profile the first trial's flight")
    ap.add_argument("--fly", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.profile:
        profile(args)
    elif args.against and not args.fly:
        against(args)
    else:
        fly(args)


if __name__ == "__main__":
    main()
