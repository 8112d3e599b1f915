import pytest

from vlcli import plugins


@pytest.fixture(autouse=True)
def fresh_plugins():
    """A fresh plugin manager per test, as per run."""
    plugins.reset()
    yield
    plugins.reset()
