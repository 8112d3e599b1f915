"""What `pip install .` (not editable) ships: every package of the source tree."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_every_package_directory_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    on_disk = {"vl_plugins", "vl_pads"}
    for init in (ROOT / "vlcli").rglob("__init__.py"):
        on_disk.add(".".join(init.parent.relative_to(ROOT).parts))
    assert on_disk == listed, f"missing from pyproject: {on_disk - listed}, stale: {listed - on_disk}"
    assert config["package-dir"]["vl_plugins"] == "plugins"
    assert config["package-dir"]["vl_pads"] == "pads"
