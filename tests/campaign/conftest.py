"""Tiny trials (1 m up, a 320x180 camera at 5 Hz, a fast landing: ~2 s of CPU a flight) and
a real Dask cluster: ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1."""

import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vlcli.cli import app

TINY = ["--start-height-m", "1", "--offset-m", "0..0.3", "--wind-mps", "0..2",
        "--gust-mps", "0..0.5", "--set", "camera.width_px=320", "--set", "camera.height_px=180",
        "--set", "camera.rate_hz=5", "--set", "vehicle.land_speed_mps=1.0",
        "--set", "vehicle.ekf_ready_s=1", "--seed", "7"]
BIN = Path(sys.executable).parent


def campaign(*args):
    return CliRunner().invoke(app, ["campaign", *TINY, *args])


@pytest.fixture(scope="session")
def local_campaign(tmp_path_factory):
    """Four trials with the truth-fed baseline on the local pool: (directory, summary)."""
    out = tmp_path_factory.mktemp("campaign") / "local"
    result = campaign("--trials", "4", "--baseline", "truth", "--workers", "2",
                      "--keep-worst", "1", "--miss-m", "0.2", "--out", str(out), "--json")
    assert result.exit_code == 0, result.output
    return out, json.loads(result.output.strip().splitlines()[-1])


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """``site``: a folder of packages the workers import from instead of this environment's
    (``python -S``: none of its site-packages), run from ``cwd``."""

    def __init__(self, workers: int, site: Path | None = None, cwd: Path | None = None):
        port = free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        self.scheduler = subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        worker = [str(BIN / "dask"), "worker"]
        env = None
        if site is not None:
            worker = [sys.executable, "-S", "-m", "distributed.cli.dask_worker"]
            env = {**os.environ, "PYTHONPATH": str(site)}
        self.workers = [subprocess.Popen(
            [*worker, self.address, "--nthreads", "1", "--no-nanny",
             "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"], env=env, cwd=cwd,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(workers)]
        self.wait(workers)

    def wait(self, n: int, timeout_s: float = 90.0) -> None:
        from distributed import Client

        with Client(self.address, timeout="60s") as client:
            client.wait_for_workers(n, timeout=timeout_s)

    def close(self) -> None:
        for p in [*self.workers, self.scheduler]:  # nothing of theirs to keep: no graceful end
            if p.poll() is None:
                p.kill()
            p.wait()


@pytest.fixture
def dask_cluster():
    if shutil.which("dask", path=str(BIN)) is None:
        pytest.fail("the dask command is not installed (pip install distributed)")
    made = []

    def start(workers: int = 2, **options) -> Cluster:
        made.append(Cluster(workers, **options))
        return made[-1]

    yield start
    for c in made:
        c.close()


def rows_without_timing(directory: Path) -> dict[int, dict]:
    from vlcli.campaign.store import read_rows
    from vlcli.campaign.trial import TIMING

    return {r["trial"]: {k: v for k, v in r.items() if k not in TIMING}
            for r in read_rows(directory / "rows.csv")}
