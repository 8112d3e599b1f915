from pathlib import Path

import pytest

from vlcli import plugins

# Real photos nobody on the project made: beside the checkout when present, never copied in.
REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"


@pytest.fixture(autouse=True)
def fresh_plugins():
    """A fresh plugin manager per test, as per run."""
    plugins.reset()
    yield
    plugins.reset()


@pytest.fixture
def realdata() -> Path:
    """``../shared/realdata``; the test is skipped where that folder is absent."""
    if not REALDATA.is_dir():
        pytest.skip("../shared/realdata is not here")
    return REALDATA
