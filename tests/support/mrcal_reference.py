"""mrcal (Debian's mrcal and python3-mrcal) as the reference the tests compare vl against: its
command-line calibration and its projection uncertainty, run in Debian's own Python (mrcal is
not in the venv). Nothing of mrcal's code is used in vl."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np

SYSTEM_PYTHON = "/usr/bin/python3"

_UNCERTAINTY = """
import json, sys
import numpy as np
import mrcal
model = mrcal.cameramodel(sys.argv[1])
args = json.load(open(sys.argv[2]))
q = np.array(args["pixels"], dtype=float)
v = mrcal.unproject(q, *model.intrinsics(), normalize=True)
out = {}
for d in args["distances"]:
    p = v if d is None else v * d
    s = mrcal.projection_uncertainty(p, model=model, atinfinity=d is None,
                                     what="worstdirection-stdev")
    out[str(d)] = [float(x) for x in s]
out["intrinsics"] = [float(x) for x in model.intrinsics()[1]]
json.dump(out, sys.stdout)
"""


def missing() -> str | None:
    """Why mrcal cannot be used here, or None."""
    if shutil.which("mrcal-calibrate-cameras") is None:
        return "mrcal-calibrate-cameras not found (apt-get install mrcal python3-mrcal)"
    probe = subprocess.run([SYSTEM_PYTHON, "-c", "import mrcal"], capture_output=True)
    if probe.returncode != 0:
        return f"{SYSTEM_PYTHON} cannot import mrcal (apt-get install python3-mrcal)"
    return None


def calibrate(corners_file: Path, outdir: Path, *, lensmodel: str, focal_px: float,
              spacing_m: float, nx: int, ny: int, size: tuple[int, int],
              extra: tuple[str, ...] = ()) -> Path:
    """``mrcal-calibrate-cameras`` on a corners file; the .cameramodel it wrote."""
    outdir.mkdir(parents=True, exist_ok=True)
    result = subprocess.run(
        ["mrcal-calibrate-cameras", "--corners-cache", str(corners_file), "--lensmodel",
         lensmodel, "--focal", f"{focal_px:g}", "--object-spacing", f"{spacing_m:g}",
         "--object-width-n", str(nx), "--object-height-n", str(ny), "--imagersize",
         str(size[0]), str(size[1]), "--outdir", str(outdir), *extra, "*"],
        capture_output=True, text=True, timeout=300)
    if result.returncode != 0:
        raise RuntimeError(f"mrcal-calibrate-cameras failed: {result.stderr[-2000:]}")
    return outdir / "camera-0.cameramodel"


def uncertainty(model: Path, pixels: np.ndarray, distances) -> dict:
    """mrcal's worst-direction projection uncertainty at ``pixels`` for each distance (None:
    at infinity), keyed by ``str(distance)``; and its intrinsics."""
    args = model.with_suffix(".args.json")
    args.write_text(json.dumps({"pixels": np.asarray(pixels).tolist(),
                                "distances": list(distances)}))
    result = subprocess.run([SYSTEM_PYTHON, "-c", _UNCERTAINTY, str(model), str(args)],
                            capture_output=True, text=True, timeout=300)
    if result.returncode != 0:
        raise RuntimeError(f"mrcal uncertainty failed: {result.stderr[-2000:]}")
    return json.loads(result.stdout)
