"""Synthetic flights for the filter tests (tests/support/filter_flights.py)."""

import pytest

from support.filter_flights import MOUNT, Step, fly, noisy_pose  # noqa: F401


@pytest.fixture
def flight():
    return fly
