"""Debian's chromium, headless, for the tests that open a report.html in a real browser."""

import os
import shutil
import subprocess

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# Outside CI a machine without chromium skips; CI (.ci/run installs it) must run these.
needs_chromium = pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                                    reason="chromium is not installed (apt-get install chromium)")


def chromium(*args, cwd):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-dev-shm-usage", "--virtual-time-budget=5000", *args],
                          capture_output=True, text=True, timeout=120, cwd=cwd)


def table_rows(dom: str, table_id: str) -> list[str]:
    """The rows (inner HTML) of the table with ``table_id`` in a page chromium dumped."""
    import re

    table = dom[dom.index(f'id="{table_id}"'):]
    return re.findall(r"<tr>(.*?)</tr>", table[:table.index("</table>")], re.S)
