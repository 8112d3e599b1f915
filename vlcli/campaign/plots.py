"""The campaign's plots (matplotlib, PNG): the touchdown error's CDF, error against wind and
start height, and where the trials touched down around the pad centre."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vlcli.replay.plots import pyplot, save

KINDS = (("", "vl (camera)", "tab:blue"), ("baseline_", "truth-fed baseline", "tab:orange"))


def _touched(rows, prefix):
    return [r for r in rows if r.get(prefix + "touchdown_error_m") is not None]


def _kinds(rows):
    return [(p, label, colour) for p, label, colour in KINDS if _touched(rows, p)]


def error_cdf(path: Path, rows: list[dict], miss_m: float) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for prefix, label, colour in _kinds(rows):
        e = np.sort([r[prefix + "touchdown_error_m"] for r in _touched(rows, prefix)]) * 100
        ax.step(e, np.arange(1, e.size + 1) / len(rows), where="post", color=colour,
                label=f"{label} ({e.size} touchdowns)")
    ax.axvline(miss_m * 100, color="tab:red", ls="--", lw=0.8, label=f"miss: {miss_m * 100:g} cm")
    ax.set_xlabel("touchdown error (cm, horizontal, from the pad centre)")
    ax.set_ylabel("share of trials")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    save(plt, fig, path)


def error_against(path: Path, rows: list[dict]) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    for ax, (key, name) in zip(axes, (("wind_mps", "wind (m/s)"),
                                      ("start_height_m", "start height (m)"))):
        for prefix, label, colour in _kinds(rows):
            pts = [(r[key], r[prefix + "touchdown_error_m"] * 100)
                   for r in _touched(rows, prefix) if r.get(key) is not None]
            if pts:
                x, y = np.array(pts, dtype=float).T
                ax.plot(x, y, ".", color=colour, ms=5, alpha=0.7, label=label)
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("touchdown error (cm)")
    axes[0].legend(fontsize=8)
    save(plt, fig, path)


def touchdown_map(path: Path, rows: list[dict], miss_m: float) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    for prefix, label, colour in _kinds(rows):
        pts = [(r[prefix + "touchdown_east_m"], r[prefix + "touchdown_north_m"])
               for r in _touched(rows, prefix) if r.get(prefix + "touchdown_north_m") is not None]
        if pts:
            e, n = np.array(pts, dtype=float).T * 100
            ax.plot(e, n, ".", color=colour, ms=6, alpha=0.7, label=label)
    limit = max(miss_m * 100 * 1.5, 12.0)
    for radius, style in ((5.0, ":"), (10.0, "--")):
        ax.add_patch(plt.Circle((0, 0), radius, fill=False, ls=style, color="0.4"))
    ax.plot([0], [0], "k+", ms=12)
    ax.set_xlim(-limit, limit)
    ax.set_ylim(-limit, limit)
    ax.set_aspect("equal")
    ax.set_xlabel("east of the pad centre (cm)")
    ax.set_ylabel("north of the pad centre (cm)")
    ax.set_title("touchdowns (circles: 5 and 10 cm; beyond the frame: clipped)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(plt, fig, path)


def write_plots(folder: Path, rows: list[dict], miss_m: float) -> list[tuple[str, Path]]:
    """The plots there are data for (none without a touchdown)."""
    folder.mkdir(parents=True, exist_ok=True)
    if not any(_touched(rows, p) for p, _, _ in KINDS):
        return []
    out = [("Touchdown error, cumulative", folder / "error_cdf.png"),
           ("Touchdown error against wind and start height", folder / "error_against.png"),
           ("Where the trials touched down", folder / "touchdown_map.png")]
    error_cdf(out[0][1], rows, miss_m)
    error_against(out[1][1], rows)
    touchdown_map(out[2][1], rows, miss_m)
    return out
