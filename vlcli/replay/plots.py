"""The replay's plots (matplotlib, PNG): position and yaw against time per pipeline with the
in-flight estimate and the truth, dropouts and state changes marked; error against height;
the latency over the flight."""

from __future__ import annotations

from pathlib import Path

import numpy as np

COMPONENTS = (("north_m", "north (m)"), ("east_m", "east (m)"), ("down_m", "down (m)"),
              ("yaw_deg", "yaw (deg)"))


def pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _series(table, key, only_valid=True):
    t = np.array([r["t_s"] for r in table if r.get(key) is not None
                  and (not only_valid or r.get("valid", True))], dtype=float)
    v = np.array([r[key] for r in table if r.get(key) is not None
                  and (not only_valid or r.get("valid", True))], dtype=float)
    return t, v


def _mark_events(ax, events, dropouts):
    for t in dropouts:
        ax.axvline(t, color="0.85", lw=0.8, zorder=0)
    for e in events:
        if e["kind"] in ("state", "abort"):
            ax.axvline(e["t_s"], color="tab:red" if e["kind"] == "abort" else "tab:purple",
                       ls="--", lw=0.8)


def save(plt, fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def trajectory(path: Path, tables: dict[str, list[dict]], events: list[dict]) -> None:
    """x (north), y (east), z (down) and yaw of the pad relative to the vehicle."""
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    first = next(iter(tables.values()))
    dropouts = [r["t_s"] for r in first if not r["detections"]]
    for ax, (key, name) in zip(axes, COMPONENTS):
        _mark_events(ax, events, dropouts)
        for label, table in tables.items():
            ax.plot(*_series(table, key), ".-", ms=2, lw=0.8, label=label)
        fkey = "flight_" + key
        if any(r.get(fkey) is not None for r in first):
            t, v = _series([dict(r, valid=r.get("flight_valid", True)) for r in first], fkey)
            ax.plot(t, v, "k:", lw=1.2, label="in flight")
        tkey = "truth_" + key
        if any(r.get(tkey) is not None for r in first):
            ax.plot(*_series(first, tkey, only_valid=False), "g-", lw=1.5, alpha=0.6,
                    label="truth")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title("pad relative to the vehicle (grey: frames without a marker; dashed: "
                      "state changes)", fontsize=9)
    axes[-1].set_xlabel("time (s, vehicle clock)")
    save(plt, fig, path)


def error_vs_height(path: Path, tables: dict[str, list[dict]]) -> bool:
    """False (nothing written) without truth."""
    if not any("error_m" in r for t in tables.values() for r in t):
        return False
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    for label, table in tables.items():
        pts = [(r["truth_down_m"], r["error_m"]) for r in table if "error_m" in r]
        h, e = np.array(pts, dtype=float).T
        ax.plot(h, e * 100, ".", ms=3, label=label)
    ax.set_xlabel("height above the pad (m, truth)")
    ax.set_ylabel("3D error (cm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(plt, fig, path)
    return True


def latency(path: Path, tables: dict[str, list[dict]], flight_latency) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 4))
    for label, table in tables.items():
        ax.plot([r["t_s"] for r in table], [r["compute_ms"] for r in table], ".", ms=2,
                label=f"{label}: replay compute")
    if flight_latency:
        t, ms = np.array(flight_latency, dtype=float).T
        ax.plot(t, ms, "k-", lw=1, label="in flight: capture to LANDING_TARGET")
    ax.set_xlabel("time (s, vehicle clock)")
    ax.set_ylabel("ms")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(plt, fig, path)
