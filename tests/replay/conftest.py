import shutil

import pytest

from support.flights import record_sim_flight


@pytest.fixture(scope="session")
def flight_log(tmp_path_factory):
    """One short recorded `vl land --sim` landing (kf filter, 640x360, from 3 m), shared by
    every replay test; tests that change it work on a copy."""
    log_dir = tmp_path_factory.mktemp("flight") / "run"
    summary = record_sim_flight(log_dir, filter="kf", estimator="joint")
    assert summary["landed"], summary
    return log_dir


@pytest.fixture
def flight_copy(flight_log, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(flight_log, copy)
    return copy
