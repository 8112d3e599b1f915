"""The same trials on a real Dask cluster (``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1) give the same rows as on the local pool; a worker killed mid-campaign
has its trial flown elsewhere, every trial once; bad schedulers are one error line."""

import csv
import dataclasses
import os
import signal

import pytest

from campaign.conftest import campaign, free_port, rows_without_timing
from vlcli.campaign.engines import parse_scheduler
from vlcli.errors import InputError


def test_a_dask_cluster_gives_the_local_pool_s_rows(local_campaign, dask_cluster, tmp_path):
    cluster = dask_cluster(2)
    out = tmp_path / "dask"
    result = campaign("--trials", "2", "--baseline", "truth", "--miss-m", "0.2", "--no-logs",
                      "--scheduler", cluster.address, "--out", str(out), "--json")
    assert result.exit_code == 0, result.output
    assert f"Dask cluster at {cluster.address}" in result.output
    local, _ = local_campaign
    mine = rows_without_timing(out)
    assert sorted(mine) == [0, 1]
    assert mine == {t: r for t, r in rows_without_timing(local).items() if t in mine}
    workers = {r["worker"] for r in csv.DictReader(open(out / "rows.csv"))}
    assert all(w.split(":")[1].isdigit() for w in workers)


def test_a_dask_localcluster_gives_the_same_rows(local_campaign, tmp_path):
    out = tmp_path / "lc"
    result = campaign("--trials", "1", "--baseline", "truth", "--miss-m", "0.2", "--no-logs",
                      "--scheduler", "local:1", "--out", str(out))
    assert result.exit_code == 0, result.output
    assert "Dask LocalCluster (1 worker)" in result.output
    local, _ = local_campaign
    assert rows_without_timing(out) == {0: rows_without_timing(local)[0]}


def test_a_worker_killed_mid_campaign_loses_no_trial_and_counts_none_twice(
        local_campaign, dask_cluster, tmp_path):
    from vlcli.campaign.run import read_spec, run_campaign

    cluster = dask_cluster(2)
    local, _ = local_campaign
    spec = dataclasses.replace(read_spec(local), trials=3)  # the local campaign's first three
    killed = []

    def progress(p):
        if p.phase == "trials" and p.done >= 1 and not killed:
            victim = cluster.workers[0]
            os.kill(victim.pid, signal.SIGKILL)  # busy with its next trial by now
            victim.wait(10)
            killed.append(victim.pid)

    summary = run_campaign(spec, tmp_path / "k", parse_scheduler(cluster.address, None),
                           logs=False, progress=progress)
    assert killed
    assert summary["flown"] == 3 and summary["errors"] == 0
    with open(tmp_path / "k" / "rows.csv", newline="") as f:
        trials = [row["trial"] for row in csv.DictReader(f)]
    assert sorted(trials) == ["0", "1", "2"]  # each once
    assert rows_without_timing(tmp_path / "k") == {
        t: r for t, r in rows_without_timing(local).items() if t < 3}


def test_an_unreachable_scheduler_is_one_error_line(tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    result = campaign("--trials", "1", "--scheduler", address, "--out", str(tmp_path / "x"))
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert lines[-1].startswith(f"error: --scheduler: cannot reach the Dask scheduler at "
                                f"{address}")
    assert not (tmp_path / "x").exists()  # nothing written


@pytest.mark.parametrize("text, message", [
    ("local:0", "'local:0': N is out of range"),
    ("localhost:8786", "is not local:N or tcp://HOST:PORT"),
    ("tcp://nohost", "is not local:N or tcp://HOST:PORT"),
])
def test_bad_scheduler_text(text, message):
    with pytest.raises(InputError, match=message):
        parse_scheduler(text, None)


def test_workers_is_for_the_local_pool():
    with pytest.raises(InputError, match="--workers sizes the local pool"):
        parse_scheduler("local:2", 2)
    with pytest.raises(InputError, match=r"--workers: 0 is out of range"):
        parse_scheduler(None, 0)


def _site_without_vl(folder):
    """This environment's packages, vl's left out (as on a machine it was never installed on)."""
    import sysconfig
    from pathlib import Path

    folder.mkdir()
    for entry in Path(sysconfig.get_paths()["purelib"]).iterdir():
        if not (entry.name.startswith(("vl-", "vl.", "__editable__")) or entry.name in (
                "vlcli", "vl_plugins", "vl_pads")):
            (folder / entry.name).symlink_to(entry)
    return folder


@pytest.mark.parametrize("version, message", [
    (None, "cannot import vl (PackageNotFoundError"),
    ("0.0.1", "has vl 0.0.1, this is vl 0.1.0: install the same vl on every worker"),
])
def test_a_worker_without_vl_or_with_another_is_refused_by_name(dask_cluster, tmp_path,
                                                                version, message):
    site = _site_without_vl(tmp_path / "site")
    if version is not None:  # another vl installed there
        info = site / f"vl-{version}.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: vl\nVersion: {version}\n")
    cluster = dask_cluster(1, site=site, cwd=tmp_path)
    result = campaign("--trials", "1", "--scheduler", cluster.address,
                      "--out", str(tmp_path / "x"))
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert "\n" not in line and line.startswith("error: --scheduler: worker tcp://127.0.0.1:")
    assert message in line, line
    assert not (tmp_path / "x").exists()


def test_a_trial_keeps_large_arrays_on_the_heap_whatever_the_nanny_set(monkeypatch):
    # a Dask nanny's MALLOC_TRIM_THRESHOLD_ turns glibc's dynamic mmap threshold off, and
    # every frame-sized array is then mapped afresh (2.2x slower trials): run_trial sets both
    # thresholds back, once per process
    import ctypes

    from vlcli.campaign import trial

    calls = []

    class Libc:
        def mallopt(self, param, value):
            calls.append((param, value))
            return 1

    monkeypatch.setattr(ctypes, "CDLL", lambda name: Libc())
    trial._malloc_as_usual.cache_clear()
    trial._malloc_as_usual()
    trial._malloc_as_usual()  # once is enough
    trial._malloc_as_usual.cache_clear()
    assert calls == [(-3, 32 * 2**20), (-1, 128 * 2**20)]
