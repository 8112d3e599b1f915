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


# The top level shows the house's rooms: capabilities are packages, only cross-cutting modules
# stand beside them.
TOP_LEVEL_MODULES = {"__init__", "__main__", "atomic", "cli", "errors", "frames", "geometry",
                     "hookspecs", "plugins", "types", "yaml_file"}
CAPABILITIES = {"calibration", "camera", "commands", "detection", "estimation", "filtering", "land",
                "mavlink", "pad", "pipeline", "sim", "synth"}


def test_the_top_level_is_grouped_by_capability():
    vlcli = ROOT / "vlcli"
    modules = {p.stem for p in vlcli.glob("*.py")}
    packages = {p.name for p in vlcli.iterdir() if (p / "__init__.py").exists()}
    assert modules <= TOP_LEVEL_MODULES, f"loose modules at the top: {modules - TOP_LEVEL_MODULES}"
    assert packages <= CAPABILITIES | {"replay"}, f"unexpected packages: {packages - CAPABILITIES}"


def test_test_only_helpers_are_not_shipped():
    shipped = [p.relative_to(ROOT).as_posix() for p in (ROOT / "vlcli").rglob("*.py")]
    for helper in (("synth", "reference.py"), ("calibration", "synthetic.py")):
        assert not (ROOT / "vlcli").joinpath(*helper).exists(), helper
    for path in shipped:
        text = (ROOT / path).read_text()
        assert "from support" not in text and "import support" not in text, path
