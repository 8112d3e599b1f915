"""The campaign's report.html in a real headless browser (Debian's chromium), as replay's: the
plots decode and the summary table renders with the JSON summary's figures."""

import re

import numpy as np
import pytest

from support.browser import chromium, needs_chromium, table_rows

pytestmark = needs_chromium


def test_the_report_renders_its_plots_and_summary(local_campaign, tmp_path):
    out, summary = local_campaign
    report = out / "report.html"
    dom = chromium("--dump-dom", report.as_uri(), cwd=tmp_path).stdout
    decoded = re.findall(r'data-decoded="(\d+)x(\d+)"', dom)
    assert len(decoded) == 3  # error CDF, error against wind and height, touchdown map
    assert all(int(w) > 300 and int(h) > 300 for w, h in decoded)
    rows = table_rows(dom, "summary")
    assert len(rows) == 3 and "vl (camera)" in rows[1] and "truth-fed baseline" in rows[2]
    cells = re.findall(r"<td>(.*?)</td>", rows[1])
    assert cells[1] == "4" and cells[3] == str(summary["landed"])
    assert float(cells[7]) == pytest.approx(summary["mean_m"], abs=1e-4)
    assert float(re.findall(r"<td>(.*?)</td>", rows[2])[7]) == pytest.approx(
        summary["baseline"]["mean_m"], abs=1e-4)
    assert dom.count("vl replay logs/trial-") == len(summary["logs"])
    shot = tmp_path / "shot.png"
    chromium("--screenshot=" + str(shot), "--window-size=1200,2400", report.as_uri(),
             cwd=tmp_path)
    import cv2

    image = cv2.imread(str(shot))
    assert image is not None and image.shape[:2] == (2400, 1200)
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 200  # the plots are drawn
