"""Synthetic flights for the filter tests (vlcli/filtering/synthetic.py)."""

import pytest

from vlcli.filtering.synthetic import MOUNT, Step, fly, noisy_pose  # noqa: F401


@pytest.fixture
def flight():
    return fly
