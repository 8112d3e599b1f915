"""``report.html``: one self-contained page (plots as data URIs, no external file; one line
of inline script marks each plot with its decoded size) with the summary table, the plots,
what was used and skipped, and the events."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from vlcli.atomic import atomic_write

COLUMNS = (("frames", "frames"), ("detection_rate", "detection rate"),
           ("pose_rate", "pose rate"), ("rmse_m", "RMSE (m)"), ("rmse_xy_m", "RMSE xy (m)"),
           ("yaw_rmse_deg", "yaw RMSE (deg)"),
           ("max_difference_from_flight_m", "max diff. from flight (m)"),
           ("compute_ms_median", "compute median (ms)"), ("compute_ms_p95", "compute p95 (ms)"))

STYLE = """body{font-family:sans-serif;margin:2em;max-width:1100px}
table{border-collapse:collapse}td,th{border:1px solid #aaa;padding:4px 8px;text-align:right}
th{background:#eee}td:first-child{text-align:left}img{max-width:100%;display:block;margin:1em 0}
.muted{color:#666}"""


# marks each image with its decoded size (data-decoded="WxH"), for a browser test to read
DECODED_SCRIPT = ("<script>for(const i of document.images){const m=()=>i.dataset."
                  "decoded=i.naturalWidth+'x'+i.naturalHeight;i.complete?m():i.onload=m}"
                  "</script>")


def image_html(title: str, png: Path) -> str:
    """A heading and the PNG inline (a data URI: the page stays one file)."""
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    return (f"<h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' "
            f"src='data:image/png;base64,{data}'>")


def cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def summary_table_html(first: str, columns, rows) -> list[str]:
    """The report's summary table (id ``summary``): ``first`` heading the labels, ``columns``
    ((key, name), ...) the cells of ``rows`` ((label, [cell, ...]), ...)."""
    e = html.escape
    return (["<h2>Summary</h2><table id='summary'><tr><th>" + e(first) + "</th>"
             + "".join(f"<th>{e(name)}</th>" for _, name in columns) + "</tr>"]
            + [f"<tr><td>{e(label)}</td>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>"
               for label, cells in rows]
            + ["</table>"])


def summary_rows(summary: dict) -> list[tuple[str, list[str]]]:
    return [(label, [cell(p.get(key)) for key, _ in COLUMNS])
            for label, p in summary["pipelines"].items()]


def write_report(path: Path, summary: dict, plots: list[tuple[str, Path]]) -> None:
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>vl replay: "
             f"{e(summary['source'])}</title><style>{STYLE}</style></head><body>",
             f"<h1>vl replay</h1><p>{e(summary['source'])} ({e(summary['kind'])}): "
             f"{summary['frames']} frames over {cell(summary['duration_s'])} s, replayed in "
             f"{cell(summary['wall_s'])} s; in-flight latency median "
             f"{cell(summary['latency_ms_median'])} ms.</p>"]
    parts.extend(summary_table_html("pipeline", COLUMNS, summary_rows(summary)))
    parts.append("<h2>Plots</h2>")
    parts.extend(image_html(title, png) for title, png in plots)
    parts.append("<h2>Input</h2><ul>" + "".join(f"<li>{e(u)}</li>" for u in summary["used"])
                 + "".join(f"<li class='muted'>skipped: {e(s)}</li>" for s in summary["skipped"])
                 + "</ul>")
    parts.append("<h2>Events</h2><table id='events'><tr><th>t (s)</th><th>kind</th>"
                 "<th>state</th><th>reason</th></tr>")
    for ev in summary["events"]:
        parts.append(f"<tr><td>{ev['t_s']:.2f}</td><td>{e(ev['kind'])}</td>"
                     f"<td>{e(ev['state'] or '')}</td><td style='text-align:left'>"
                     f"{e(ev['reason'])}</td></tr>")
    parts.append("</table>" + DECODED_SCRIPT + "</body></html>\n")
    text = "".join(parts)
    atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))
