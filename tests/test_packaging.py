"""What `pip install .` (not editable) ships: every package of the source tree."""

import ast
import graphlib
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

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
                     "hookspecs", "plugin_calls", "plugins", "types", "yaml_file"}
CAPABILITIES = {"calibration", "campaign", "camera", "commands", "detection", "estimation",
                "filtering", "land", "mavlink", "pad", "pipeline", "sim", "survey", "synth", "web"}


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


MAX_TRACKED_BYTES = 1_000_000  # a wheel, a video or a model does not belong in the tree


def test_git_tracks_no_file_over_1_mb():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                            check=True).stdout.decode().split("\0")
    large = {name: (ROOT / name).stat().st_size for name in listed
             if name and (ROOT / name).is_file()
             and (ROOT / name).stat().st_size > MAX_TRACKED_BYTES}
    assert not large, f"tracked files over 1 MB (install them with pip, or fetch them): {large}"


def _vlcli_imports() -> dict[str, set[str]]:
    """Each vlcli module and the vlcli modules it imports anywhere (inside functions too)."""
    modules = {}
    for path in (ROOT / "vlcli").rglob("*.py"):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        modules[name] = path
    graph = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    found.add(sub if sub in modules else node.module)
            elif isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
        graph[name] = {m for m in found if m in modules and m != name}
    return graph


def test_vlcli_modules_import_each_other_without_a_cycle():
    graph = _vlcli_imports()
    assert "vlcli.estimation.focal" in graph["vlcli.estimation.planar"]  # it sees the imports
    try:
        tuple(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}", pytrace=False)
