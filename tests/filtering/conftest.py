"""Synthetic flights for the filter tests (tests/support/filter_flights.py)."""

import pytest

from support.filter_flights import fly


@pytest.fixture
def flight():
    return fly
