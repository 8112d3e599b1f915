"""``vl locate --points`` on a large CSV: time and memory against the rows (docs/performance.md,
"Points CSV size").

    python bench/points_rows.py [--rows 200000] [--base 20000] [--seed 1]

Writes a CSV of ``--base`` and one of ``--rows`` exact references (the synthetic pinhole camera
1280x720, f 900 px, 20 m up, tilted 25 degrees), then in a fresh process for each reads it
(``read_points``), fits it and positions the camera with the camera file
(``locate_points``), and turns the result into its ``--json`` object. Prints seconds and the
memory the work added to the process (peak resident size less the size after the imports),
and the ratios of the large file to the small one, per row: 1.0 is linear growth.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import look_down_pose
from vlcli.synth.ground_points import ground_references

CAMERA = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)

WORKER = """
import json, resource, sys, time
from vlcli.pipeline.points_csv import CameraRequest, locate_points, read_points
from vlcli.camera import CameraModel
camera = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
before_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start = time.perf_counter()
(table,) = read_points(sys.argv[1])
result = locate_points(table, CameraRequest(camera=camera))
json.dumps(result.to_json())
seconds = time.perf_counter() - start
after_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"seconds": seconds, "added_mb": (after_kb - before_kb) / 1024,
                  "method": result.camera_position.method}))
"""


def write_csv(path: Path, rows: int, seed: int) -> None:
    pose = look_down_pose(0.3, -0.2, 20.0, 15.0, tilt_x_deg=25.0)
    refs = ground_references(CAMERA, pose, rows, 0.0, np.random.default_rng(seed))
    with open(path, "w") as f:
        f.write("x_m,y_m,u_px,v_px\n")
        for w, p in zip(refs.world_xy_m.tolist(), refs.exact_px.tolist()):
            f.write(f"{w[0]!r},{w[1]!r},{p[0]!r},{p[1]!r}\n")


def measure(path: Path) -> dict:
    done = subprocess.run([sys.executable, "-c", WORKER, str(path)], capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=200_000)
    parser.add_argument("--base", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        got = {}
        for rows in (args.base, args.rows):
            path = Path(tmp) / f"{rows}.csv"
            write_csv(path, rows, args.seed)
            got[rows] = measure(path)
    print("| rows | seconds | memory added MB |\n|---|---|---|")
    for rows, g in got.items():
        print(f"| {rows} | {g['seconds']:.2f} | {g['added_mb']:.0f} |")
    scale = args.rows / args.base
    small, large = got[args.base], got[args.rows]
    print(f"\nper row, {args.rows} against {args.base} rows: time x"
          f"{large['seconds'] / small['seconds'] / scale:.2f}, memory x"
          f"{max(large['added_mb'], 1e-9) / max(small['added_mb'], 1e-9) / scale:.2f}"
          " (1.00: linear)")


if __name__ == "__main__":
    main()
