"""report.html in a real headless browser (Debian's chromium): the plots decode and the
summary table renders."""

import re

import numpy as np
from typer.testing import CliRunner

from support.browser import chromium, needs_chromium, table_rows
from vlcli.cli import app

pytestmark = needs_chromium


def test_report_renders_its_plots_and_table(flight_log, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["replay", str(flight_log), "--compare", "joint,ippe",
                                      "--out", str(out), "--summary"])
    assert result.exit_code == 0, result.output
    report = out / "report.html"
    import cv2

    video = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert video.get(cv2.CAP_PROP_FRAME_COUNT) > 50  # the annotated video, one frame a frame
    video.release()
    dom = chromium("--dump-dom", report.as_uri(), cwd=tmp_path).stdout
    decoded = re.findall(r'data-decoded="(\d+)x(\d+)"', dom)
    assert len(decoded) == 3  # trajectory, error against height, latency
    assert all(int(w) > 300 and int(h) > 200 for w, h in decoded)
    rows = table_rows(dom, "summary")
    assert len(rows) == 3 and "joint" in rows[1] and "ippe" in rows[2]
    cells = re.findall(r"<td>(.*?)</td>", rows[1])
    assert cells[0] == "joint" and cells[1].isdigit() and int(cells[1]) > 50  # frames
    shot = tmp_path / "shot.png"
    chromium("--screenshot=" + str(shot), "--window-size=1200,2400", report.as_uri(),
             cwd=tmp_path)
    import cv2

    image = cv2.imread(str(shot))
    assert image is not None and image.shape[:2] == (2400, 1200)
    # plots are drawn: many distinct colours, far from a blank page
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 200
