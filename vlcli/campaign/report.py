"""The campaign's ``report.html``: one self-contained page with the summary table (vl against
the truth-fed baseline), the conditions the failures came under, the plots and the trials
whose logs were kept (each a ``vl replay`` away)."""

from __future__ import annotations

import html
from pathlib import Path

from vlcli.atomic import atomic_write
from vlcli.campaign.spec import CONDITIONS, CampaignSpec
from vlcli.replay.report import DECODED_SCRIPT, STYLE, cell, image_html, summary_table_html

COLUMNS = (("trials", "trials"), ("errors", "raised"), ("landed", "landed"),
           ("landed_percent", "landed %"), ("within_5cm_percent", "within 5 cm %"),
           ("within_10cm_percent", "within 10 cm %"), ("mean_m", "mean (m)"),
           ("median_m", "median (m)"), ("p95_m", "p95 (m)"), ("max_m", "max (m)"))


def summary_rows(summary: dict) -> list[tuple[str, list[str]]]:
    rows = [("vl (camera)", [cell(summary.get(k)) for k, _ in COLUMNS])]
    rows[0][1][0] = cell(summary["flown"])
    if "baseline" in summary:
        rows.append(("truth-fed baseline", [cell(summary["baseline"].get(k))
                                            for k, _ in COLUMNS]))
    return rows


def write_report(path: Path, spec: CampaignSpec, summary: dict, bins: dict,
                 plots: list[tuple[str, Path]], logs: list[dict]) -> None:
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>vl campaign: "
             f"{summary['flown']} trials</title><style>{STYLE}</style></head><body>",
             "<h1>vl campaign</h1>",
             f"<p>{summary['flown']} of {spec.trials} trials flown (seeds {spec.seed} to "
             f"{spec.seed + spec.trials - 1}), strategy {e(spec.strategy)} on "
             f"{e(spec.autopilot)}, {e(spec.detector)} + {e(spec.estimator)} + "
             f"{e(spec.filter)}, world {e(spec.world)}; a miss is beyond "
             f"{spec.miss_m * 100:g} cm. {summary['failed']} failed.</p>"]
    parts.extend(summary_table_html("flights", COLUMNS, summary_rows(summary)))
    parts.append("<h2>Conditions</h2><table id='conditions'><tr><th>condition</th>"
                 "<th>drawn</th></tr>")
    for name, c in CONDITIONS.items():
        parts.append(f"<tr><td>{e(c.option)}</td><td>{e(spec.condition(name).text())}</td></tr>")
    parts.append("</table>")
    parts.append("<h2>Where the failures are</h2>")
    if not bins:
        parts.append("<p class='muted'>No condition varies.</p>")
    for name, rows in bins.items():
        parts.append(f"<h3>{e(CONDITIONS[name].option)}</h3><table class='bins'><tr>"
                     "<th>bin</th><th>trials</th><th>failed</th><th>failed %</th></tr>")
        for b in rows:
            label = f"{b['lo']:g}" if b["lo"] == b["hi"] else f"{b['lo']:.3g} to {b['hi']:.3g}"
            parts.append(f"<tr><td>{e(label)}</td><td>{b['trials']}</td><td>{b['failed']}"
                         f"</td><td>{cell(b['failed_percent'])}</td></tr>")
        parts.append("</table>")
    parts.append("<h2>Plots</h2>")
    parts.extend(image_html(title, png) for title, png in plots)
    parts.append("<h2>Kept logs</h2>")
    if logs:
        parts.append("<table id='logs'><tr><th>trial</th><th>seed</th><th>why</th>"
                     "<th>touchdown (m)</th><th>outcome</th><th>replay</th></tr>")
        for log in logs:
            parts.append(f"<tr><td>{log['trial']}</td><td>{log['seed']}</td>"
                         f"<td>{e(log['why'])}</td><td>{cell(log['touchdown_error_m'])}</td>"
                         f"<td style='text-align:left'>{e(log['outcome'] or '')}</td>"
                         f"<td style='text-align:left'><code>vl replay {e(log['path'])}"
                         "</code></td></tr>")
        parts.append("</table>")
    else:
        parts.append("<p class='muted'>None kept.</p>")
    parts.append(DECODED_SCRIPT + "</body></html>\n")
    text = "".join(parts)
    atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))
