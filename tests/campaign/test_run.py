"""A small campaign through the command: rows, summary, JSON, logs kept for vl replay; a trial
that raises is a row; Ctrl-C keeps what finished; --resume flies only what is missing."""

import csv
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from campaign.conftest import BIN, TINY, campaign, rows_without_timing
from vlcli.campaign.draw import trial_conditions
from vlcli.campaign.run import read_spec
from vlcli.campaign.store import COLUMNS, read_rows


def test_rows_summary_and_json_agree(local_campaign):
    out, summary = local_campaign
    rows = read_rows(out / "rows.csv")
    assert sorted(r["trial"] for r in rows) == [0, 1, 2, 3]
    parquet = pq.read_table(out / "rows.parquet").to_pylist()
    assert sorted(parquet, key=lambda r: r["trial"]) == sorted(rows, key=lambda r: r["trial"])
    spec = read_spec(out)
    for r in rows:  # each row's conditions are its seed's draw
        drawn = trial_conditions(spec, r["trial"])
        assert {k: r[k] for k in drawn} == drawn
        assert r["seed"] == 7 + r["trial"] and r["start_height_m"] == 1.0
        assert 0 <= r["offset_m"] <= 0.3 and 0 <= r["wind_mps"] <= 2
        assert r["error"] is None and r["baseline_error"] is None
        # the error is the touchdown's distance (each rounded to 0.1 mm)
        assert abs(r["touchdown_error_m"] - np.hypot(r["touchdown_north_m"],
                                                     r["touchdown_east_m"])) <= 1e-4
    errors = np.array([r["touchdown_error_m"] for r in rows])
    base = np.array([r["baseline_touchdown_error_m"] for r in rows])
    assert summary["trials"] == 4 and summary["flown"] == 4
    assert summary["landed"] == sum(r["landed"] for r in rows)
    assert summary["within_10cm"] == sum(r["landed"] and e <= 0.10 for r, e in zip(rows, errors))
    assert summary["mean_m"] == pytest.approx(errors.mean(), abs=1e-4)
    assert summary["p95_m"] == pytest.approx(np.percentile(errors, 95), abs=1e-4)
    assert summary["max_m"] == errors.max()
    assert summary["baseline"]["mean_m"] == pytest.approx(base.mean(), abs=1e-4)
    assert summary["baseline"]["max_m"] == base.max()
    assert summary["failed"] == sum(not r["landed"] or e > 0.2 for r, e in zip(rows, errors))
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["mean_m"] == summary["mean_m"] and "failure_bins" in on_disk
    bins = on_disk["failure_bins"]
    assert set(bins) == {"offset_m", "wind_mps", "wind_from_deg", "gust_mps"}  # what varies
    assert sum(b["trials"] for b in bins["wind_mps"]) == 4
    assert sum(b["failed"] for b in bins["wind_mps"]) == summary["failed"]


def test_failed_and_worst_trials_keep_a_log_vl_replay_reads(local_campaign):
    from vlcli.land.log import open_log

    out, summary = local_campaign
    rows = {r["trial"]: r for r in read_rows(out / "rows.csv")}
    failed = sorted(t for t, r in rows.items() if not r["landed"]
                    or r["touchdown_error_m"] > 0.2)
    rest = sorted((t for t in rows if t not in failed), key=lambda t: -rows[t]["touchdown_error_m"])
    wanted = failed + rest[:1]
    assert summary["logs"] == [f"logs/trial-{t:05d}" for t in sorted(wanted)]
    for t in wanted:
        folder = out / "logs" / f"trial-{t:05d}"
        log = open_log(folder)
        assert log.config["campaign"] == {"trial": t, "seed": 7 + t}
        kept = json.loads((folder / "campaign_trial.json").read_text())
        # flown again, recorded: the same landing
        assert kept["reflown"]["touchdown_error_m"] == rows[t]["touchdown_error_m"]
    report = (out / "report.html").read_text()
    assert report.count("vl replay logs/trial-") == len(wanted)


def test_a_trial_that_raises_is_a_row_and_resume_flies_it_again(tmp_path):
    """The camera file vanishes after the checks (as on a worker that lacks it): the trials
    flown after it raise, each a row with its error; the campaign finishes; --resume flies
    them again once the file is back."""
    from vlcli.campaign.engines import LocalPool
    from vlcli.campaign.run import campaign_spec, run_campaign

    from vlcli.camera.file import load_camera, save_camera

    camera = tmp_path / "cam.yaml"
    save_camera(load_camera("seed-002"), camera)
    kept = camera.read_bytes()
    given = {"trials": 3, "seed": 7, "camera": str(camera), "start_height_m": "1",
             "offset_m": "0..0.3", "sets": ["camera.width_px=320", "camera.height_px=180",
                                            "camera.rate_hz=5", "vehicle.land_speed_mps=1.0",
                                            "vehicle.ekf_ready_s=1"]}
    spec = campaign_spec(None, given)
    out = tmp_path / "c"

    def progress(p):
        if p.phase == "trials" and p.done == 1 and camera.exists():
            camera.unlink()

    summary = run_campaign(spec, out, lambda: LocalPool(1), logs=False, progress=progress)
    rows = {r["trial"]: r for r in read_rows(out / "rows.csv")}
    assert sorted(rows) == [0, 1, 2]
    assert rows[0]["error"] is None and rows[0]["landed"]
    assert "cam.yaml" in rows[2]["error"] and rows[2]["landed"] is None
    assert summary["errors"] == sum(1 for r in rows.values() if r["error"])
    assert summary["errors"] >= 1 and summary["failed"] >= 1
    camera.write_bytes(kept)
    again = run_campaign(read_spec(out), out, lambda: LocalPool(1), resume=True, logs=False)
    rows2 = {r["trial"]: r for r in read_rows(out / "rows.csv")}
    assert again["errors"] == 0 and sorted(rows2) == [0, 1, 2]
    assert rows2[0] == rows[0]  # kept, not flown again
    assert rows2[2]["error"] is None and rows2[2]["landed"]


def test_ctrl_c_keeps_what_finished_and_resume_flies_the_rest(local_campaign, tmp_path):
    out = tmp_path / "c"
    # env --default-signal: Ctrl-C as a terminal delivers it, whatever this process ignores
    # (a library's system() call in another thread ignores SIGINT process-wide while it runs,
    # and a child started meanwhile inherits that)
    args = ["env", "--default-signal=INT", str(BIN / "vl"), "campaign", *TINY, "--trials", "4",
            "--baseline", "truth",
            "--workers", "1", "--no-logs", "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if (out / "rows.csv").exists() and len(read_rows(out / "rows.csv")) >= 1:
            break
        time.sleep(0.2)
    # what the process does with SIGINT, said if it goes wrong (a blocked or ignored signal
    # is inherited from whatever started it)
    status = Path(f"/proc/{proc.pid}/status")
    sig = [ln for ln in status.read_text().splitlines() if ln.startswith(("SigBlk", "SigIgn"))] \
        if status.exists() else []
    os.killpg(proc.pid, signal.SIGINT)  # as the terminal's Ctrl-C: the whole group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stderr, sig, len(read_rows(out / "rows.csv")))
    assert stderr.strip().splitlines()[-1].startswith("error: stopped (SIGINT) with ")
    assert "--resume" in stderr and "Traceback" not in stderr
    finished = read_rows(out / "rows.csv")
    assert 1 <= len(finished) < 4  # tiny trials: one more may finish before the signal lands
    assert (out / "report.html").exists() and (out / "summary.json").exists()
    assert json.loads((out / "summary.json").read_text())["flown"] == len(finished)
    result = campaign("--resume", str(out), "--json")
    assert result.exit_code != 0 and "--resume flies the campaign DIR holds" in result.output
    from typer.testing import CliRunner

    from vlcli.cli import app

    result = CliRunner().invoke(app, ["campaign", "--resume", str(out), "--no-logs", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output.strip().splitlines()[-1])["flown"] == 4
    with open(out / "rows.csv", newline="") as f:
        lines = list(csv.reader(f))
    assert lines[0] == COLUMNS and len(lines) == 5  # each trial once
    # the same rows as the campaign flown in one go
    local, _ = local_campaign
    assert rows_without_timing(out) == rows_without_timing(local)
