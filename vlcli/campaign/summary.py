"""The answer from the rows: landed, within 5 / 10 cm, the touchdown error's distribution,
for vl's camera and for the truth-fed baseline; the conditions the failures came under."""

from __future__ import annotations

import numpy as np

from vlcli.campaign.spec import CONDITIONS, CampaignSpec

BINS = 4


def flight_stats(rows: list[dict], prefix: str = "") -> dict:
    """One flight kind's figures over ``rows`` (errors in m; ``None`` without a touchdown)."""
    errors = np.array([r[prefix + "touchdown_error_m"] for r in rows
                       if r.get(prefix + "touchdown_error_m") is not None], dtype=float)
    landed = [r for r in rows if r.get(prefix + "landed")]

    def within(limit_m):
        return sum(1 for r in landed if r[prefix + "touchdown_error_m"] is not None
                   and r[prefix + "touchdown_error_m"] <= limit_m)

    n = len(rows)

    def stat(f):
        return round(float(f(errors)), 4) if errors.size else None

    return {"trials": n, "errors": sum(1 for r in rows if r.get(prefix + "error")),
            "landed": len(landed), "within_5cm": within(0.05), "within_10cm": within(0.10),
            "landed_percent": _pct(len(landed), n), "within_5cm_percent": _pct(within(0.05), n),
            "within_10cm_percent": _pct(within(0.10), n),
            "mean_m": stat(np.mean), "median_m": stat(np.median),
            "p95_m": stat(lambda e: np.percentile(e, 95)), "max_m": stat(np.max)}


def _pct(k: int, n: int) -> float | None:
    return round(100.0 * k / n, 1) if n else None


def failed(row: dict, miss_m: float) -> bool:
    """A trial that raised, did not land, or touched down beyond ``miss_m``."""
    err = row.get("touchdown_error_m")
    return bool(row.get("error")) or not row.get("landed") or err is None or err > miss_m


def summarize(spec: CampaignSpec, rows: list[dict]) -> dict:
    summary = {"trials": spec.trials, **{k: v for k, v in flight_stats(rows).items()
                                         if k != "trials"}, "flown": len(rows),
               "failed": sum(failed(r, spec.miss_m) for r in rows), "miss_m": spec.miss_m}
    if spec.baseline != "none":
        summary["baseline"] = flight_stats(rows, "baseline_")
        mean, base = summary["mean_m"], summary["baseline"]["mean_m"]
        summary["mean_ratio"] = round(mean / base, 3) if mean is not None and base else None
    return summary


def failure_bins(spec: CampaignSpec, rows: list[dict]) -> dict[str, list[dict]]:
    """Per condition that varies: its bins (equal width over the drawn range, or each value of
    a list) with the trials and failures in each."""
    out = {}
    for name in CONDITIONS:
        cond = spec.condition(name)
        if not cond.varies():
            continue
        values = np.array([r[name] for r in rows], dtype=float)
        if cond.kind == "choice":
            edges = [(v, v) for v in sorted(set(cond.values))]
        else:
            e = np.linspace(cond.values[0], cond.values[1], BINS + 1)
            edges = list(zip(e[:-1], e[1:]))
        bins = []
        for i, (lo, hi) in enumerate(edges):
            last = i == len(edges) - 1
            inside = [r for r, v in zip(rows, values)
                      if (v == lo if lo == hi else lo <= v < hi or (last and v == hi))]
            fails = sum(failed(r, spec.miss_m) for r in inside)
            bins.append({"lo": float(lo), "hi": float(hi), "trials": len(inside),
                         "failed": fails, "failed_percent": _pct(fails, len(inside))})
        out[name] = bins
    return out


def worst(rows: list[dict], spec: CampaignSpec) -> list[int]:
    """The trials whose logs are kept: every failed one, then the ``keep_worst`` widest
    touchdowns of the rest."""
    fails = [r["trial"] for r in rows if failed(r, spec.miss_m)]
    rest = sorted((r for r in rows if not failed(r, spec.miss_m)),
                  key=lambda r: -r["touchdown_error_m"])
    return fails + [r["trial"] for r in rest[:spec.keep_worst]]
