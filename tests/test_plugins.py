"""The plugin system: built-ins and third-party packages found the same way."""

import json
import textwrap
import warnings

import pytest
from typer.testing import CliRunner

from vlcli import plugins
from vlcli.cli import app
from vlcli.errors import InputError
from vlcli.pad.resolve import resolve_pad

DEMO_PLUGIN = '''
from vlcli.hookspecs import hookimpl
from vlcli.pad import Marker, Pad


class EveryFrameNothing:
    def detect(self, image):
        return []


@hookimpl
def register_pads(register):
    register("demo-pad", lambda: Pad(
        "demo-pad",
        markers=(Marker(7, 0.1, (0.0, 0.0), "DICT_4X4_50"),),
        bounds_m=(-0.07, -0.07, 0.07, 0.07),
    ))


@hookimpl
def register_detectors(register):
    register("nothing", lambda pad, camera: EveryFrameNothing())
'''


def install_fake_distribution(root, dist_name, version, entry_points, modules):
    """Lay out a package the way pip installs one: modules plus a .dist-info with entry points."""
    for module, source in modules.items():
        (root / f"{module}.py").write_text(textwrap.dedent(source))
    info = root / f"{dist_name.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist_name}\nVersion: {version}\n")
    lines = "\n".join(f"{name} = {target}" for name, target in entry_points.items())
    (info / "entry_points.txt").write_text(f"[vl]\n{lines}\n")


@pytest.fixture
def third_party(tmp_path, monkeypatch):
    install_fake_distribution(tmp_path, "vl-demo", "1.2.3", {"demo": "vl_demo_plugin"},
                              {"vl_demo_plugin": DEMO_PLUGIN})
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_builtin_pads_are_registered_through_entry_points():
    registry = plugins.registry()
    assert {"aruco-8", "nested-squares", "aruco-single", "apriltag-single", "aruco-nested"} <= set(
        registry.names("pads"))
    pad = registry.get("pads", "aruco-8")
    assert pad.plugin.package == "vl"
    assert pad.plugin.name == "pads"


def test_third_party_plugin_is_listed_and_used(third_party):
    registry = plugins.registry()
    entry = registry.get("pads", "demo-pad")
    assert (entry.plugin.package, entry.plugin.version) == ("vl-demo", "1.2.3")
    assert "aruco-8" in registry.names("pads")  # installed beside the built-ins
    pad = resolve_pad("demo-pad")
    assert [m.id for m in pad.markers] == [7]
    detector = registry.get("detectors", "nothing").factory(pad, None)
    assert detector.detect(None) == []

    result = CliRunner().invoke(app, ["plugins", "--json"])
    assert result.exit_code == 0, result.output
    listed = json.loads(result.stdout)["registered"]
    assert {"name": "demo-pad", "kind": "pad", "plugin": "demo", "package": "vl-demo",
            "version": "1.2.3"} in listed
    assert {"name": "nothing", "kind": "detector", "plugin": "demo", "package": "vl-demo",
            "version": "1.2.3"} in listed


def test_plugin_table_lists_third_party(third_party):
    result = CliRunner().invoke(app, ["plugins"])
    assert result.exit_code == 0
    assert "demo-pad" in result.stdout and "vl-demo" in result.stdout


def test_broken_plugin_is_reported_and_skipped(tmp_path, monkeypatch):
    install_fake_distribution(tmp_path, "vl-broken", "0.1", {"broken": "vl_broken_plugin"},
                              {"vl_broken_plugin": "raise ImportError('needs libfoo')\n"})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(plugins.PluginLoadWarning, match="'broken'.*needs libfoo"):
        registry = plugins.registry()
    assert "aruco-8" in registry.names("pads")  # the built-ins still load
    assert registry.failed[0][0] == "broken"

    result = CliRunner().invoke(app, ["plugins", "--json"])
    assert result.exit_code == 0
    assert "warning: plugin 'broken' failed to load" in result.stderr
    assert json.loads(result.stdout)["failed"][0]["plugin"] == "broken"


def test_misspelled_hook_fails_loudly_and_is_skipped(tmp_path, monkeypatch):
    source = ("from vlcli.hookspecs import hookimpl\n\n"
              "@hookimpl\ndef register_detector(register):\n    register('x', None)\n")
    install_fake_distribution(tmp_path, "vl-typo", "0.1", {"typo": "vl_typo_plugin"},
                              {"vl_typo_plugin": source})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(plugins.PluginLoadWarning, match="register_detector"):
        registry = plugins.registry()
    assert [name for name, _ in registry.failed] == ["typo"]
    assert "x" not in registry.names("detectors")


def test_plugin_whose_hook_raises_is_skipped(tmp_path, monkeypatch):
    source = ("from vlcli.hookspecs import hookimpl\n\n"
              "@hookimpl\ndef register_pads(register):\n"
              "    register('half', None)\n    raise RuntimeError('oops')\n")
    install_fake_distribution(tmp_path, "vl-raises", "0.1", {"raises": "vl_raises_plugin"},
                              {"vl_raises_plugin": source})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(plugins.PluginLoadWarning, match="oops"):
        registry = plugins.registry()
    assert "half" not in registry.names("pads")
    assert "aruco-8" in registry.names("pads")


def test_in_process_plugin_and_fresh_manager_per_run():
    class Local:
        @staticmethod
        @plugins.hookspecs.hookimpl
        def register_pads(register):
            register("aruco-8", lambda: "overridden")

    pm = plugins.get_plugin_manager()
    pm.add(Local(), name="local")
    registry = plugins.collect(pm)
    assert registry.get("pads", "aruco-8").factory() == "overridden"  # later plugins win
    # a new manager knows nothing of the in-process plugin
    assert plugins.collect(plugins.get_plugin_manager()).get("pads", "aruco-8").plugin.name == "pads"


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(InputError, match=r"unknown detector 'nope' \(known: "):
        plugins.registry().get("detectors", "nope")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="aruco-8"):
            resolve_pad("no-such-pad")
