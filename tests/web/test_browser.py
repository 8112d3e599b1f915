"""The live view in Debian's headless chromium during a `vl land --sim --web` flight: the
camera stream updates in the page, the page follows the state to `landed`, and a screenshot
of it is far from blank."""

import asyncio
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from support.cdp import CHROMIUM, Browser

# Outside CI a machine without chromium skips; CI (.ci/run installs it) must run this.
pytestmark = pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                                reason="chromium is not installed (apt-get install chromium)")

FLIGHT = [sys.executable, "-m", "vlcli", "land", "--sim", "--set", "camera.width_px=640",
          "--set", "camera.height_px=360", "--start-height-m", "3", "--speedup", "2",
          "--pad-north-m", "0.8", "--pad-east-m", "0.5",
          "--web", "127.0.0.1:0", "--json"]
# the stream as the page shows it: a sample of the <img>'s pixels, drawn into a canvas
STREAM_HASH = """(() => {
  const i = document.getElementById("camera");
  if (!i.naturalWidth) return null;
  const c = document.createElement("canvas"); c.width = i.naturalWidth; c.height = i.naturalHeight;
  const g = c.getContext("2d"); g.drawImage(i, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let h = 0; for (let k = 0; k < d.length; k += 61) h = (h * 31 + d[k]) | 0;
  return [c.width, c.height, h];
})()"""


def _address(proc, said):
    for line in proc.stderr:
        said.append(line)
        if line.startswith("web view: http"):
            return line.split()[2]
    return None


async def _watch(url, proc):
    async with Browser() as browser:
        page = await browser.open(url)
        hashes, states = set(), ""
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            sample = await page.eval(STREAM_HASH)
            if sample is not None:
                hashes.add(tuple(sample))
            states = await page.eval("document.body.dataset.states || ''")
            if "landed" in states.split(",") and len(hashes) >= 3:
                break
            if proc.poll() is not None and "landed" not in states:
                await asyncio.sleep(1.0)  # the page's last poll
            await asyncio.sleep(0.2)
        text = await page.eval("document.body.innerText")
        return hashes, states, text, await page.screenshot_png()


def test_the_page_follows_a_sim_flight_to_landed(tmp_path):
    import cv2

    proc = subprocess.Popen([*FLIGHT, "--log-dir", str(tmp_path / "run")], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    said = []
    try:
        url = _address(proc, said)
        assert url is not None, "".join(said)
        threading.Thread(target=lambda: said.extend(proc.stderr), daemon=True).start()
        hashes, states, text, png = asyncio.run(_watch(url, proc))
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, "".join(said)
    assert '"landed":true' in out.splitlines()[-1]
    # the stream updated in the page: several different pictures at the stream's size
    assert len(hashes) >= 3 and {(w, h) for w, h, _ in hashes} == {(640, 360)}
    history = states.split(",")
    assert "descend" in history and "landed" in history, states
    assert history.index("descend") < history.index("landed")
    assert "touchdown (estimate)" in text and "State changes" in text
    shot = tmp_path / "live-view.png"
    shot.write_bytes(png)
    image = cv2.imread(str(shot))
    assert image is not None and image.shape[:2] == (900, 1200)
    # far from blank: the camera picture, the plot and the text
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 200
    camera = image[60:400, 10:650]  # where the stream's picture sits
    assert camera.std() > 20
