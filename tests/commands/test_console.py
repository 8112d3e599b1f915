"""The console helper every command prints through: text as text, names whole and relative."""

import os

from vlcli.commands.console import display_name, name_column, print_table, say, styled, table


def test_names_under_the_working_directory_are_shown_relative(tmp_path, monkeypatch):
    (tmp_path / "v").mkdir()
    (tmp_path / "v" / "clip.mp4").write_bytes(b"")
    monkeypatch.chdir(tmp_path)
    assert display_name(tmp_path / "v" / "a.png") == os.path.join("v", "a.png")
    assert display_name(f"{tmp_path}/v/clip.mp4#12") == "v/clip.mp4#12"
    assert display_name("relative/as/given.png") == "relative/as/given.png"
    assert display_name("/elsewhere/a.png") == "/elsewhere/a.png"


def test_markup_in_names_prints_as_text(capsys):
    t = table("views of [b]it")
    name_column(t, "view")
    t.add_column("status")
    t.add_row("a[/b].png", styled(("rejected", "red"), ": [x]"))
    t.add_row("[left].png", "used")
    print_table(t)
    say("wrote ", "[/i]c.yaml")
    out = capsys.readouterr().out
    for text in ("views of [b]it", "a[/b].png", "rejected: [x]", "[left].png",
                 "wrote [/i]c.yaml"):
        assert text in out


def test_a_piped_table_is_as_wide_as_its_longest_name(capsys):
    long_name = "/" + "/".join(["folder"] * 40) + "/view.png"
    t = table()
    name_column(t, "view")
    t.add_row(long_name)
    print_table(t)
    lines = capsys.readouterr().out.splitlines()
    assert any(long_name in line for line in lines)
    assert max(len(line) for line in lines) == len(long_name) + 4  # the borders and padding
