"""Per-frame rows and the summary of a replay: detections, pose, sigma, the filtered state,
the in-flight state and the truth beside them."""

from __future__ import annotations

import math
import statistics

import numpy as np

from vlcli.replay.run import PipelineRun, Replay


def truth_of(frame_truth: dict) -> tuple[np.ndarray, float | None] | None:
    """The pad relative to the vehicle (NED, m) and the pad's heading (rad), from a
    simulator's truth; None without one."""
    p, pad = frame_truth.get("p_ned_m"), frame_truth.get("pad_ned_m")
    if p is None or pad is None:
        return None
    yaw = frame_truth.get("pad_yaw_deg")
    return (np.asarray(pad, dtype=float) - np.asarray(p, dtype=float),
            None if yaw is None else math.radians(float(yaw)))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def rows(run: PipelineRun, flight: dict) -> list[dict]:
    out = []
    for ref, inp, res in zip(run.refs, run.inputs, run.results):
        s = res.state
        pose = res.pose
        pos = np.asarray(s.position_ned_m, dtype=float)
        cov = np.asarray(s.covariance, dtype=float)
        row = {
            "frame": res.frame_index, "t_s": res.t_capture_s,
            "markers": " ".join(str(d.marker_id) for d in res.detections),
            "detections": len(res.detections),
            "pose_x_m": None, "pose_y_m": None, "pose_z_m": None, "pose_sigma_m": None,
            "reprojection_px": None,
            "accepted": res.accepted, "valid": bool(s.valid),
            "north_m": float(pos[0]), "east_m": float(pos[1]), "down_m": float(pos[2]),
            "yaw_deg": None if s.yaw_pad_rad is None else math.degrees(s.yaw_pad_rad),
            "sigma_m": float(math.sqrt(max(0.0, float(np.trace(cov[:3, :3]))))),
            "stale_s": float(s.stale_s), "height_source": s.height_source,
            "compute_ms": res.compute_s * 1000, "reason": res.reason,
            "roll_deg": None if inp.attitude is None else math.degrees(inp.attitude.roll_rad),
            "pitch_deg": None if inp.attitude is None else math.degrees(inp.attitude.pitch_rad),
            "rangefinder_m": inp.rangefinder_m,
        }
        if pose is not None:
            t = np.asarray(pose.t_pad_cam_m, dtype=float)
            row.update(pose_x_m=float(t[0]), pose_y_m=float(t[1]), pose_z_m=float(t[2]),
                       pose_sigma_m=float(math.sqrt(max(0.0, float(np.trace(
                           np.asarray(pose.covariance)[:3, :3]))))),
                       reprojection_px=float(pose.reprojection_px))
        f = flight.get(res.t_capture_s)
        if f is not None:
            fp = np.asarray(f.position_ned_m, dtype=float)
            row.update(flight_north_m=float(fp[0]), flight_east_m=float(fp[1]),
                       flight_down_m=float(fp[2]), flight_valid=bool(f.valid),
                       flight_yaw_deg=None if f.yaw_pad_rad is None
                       else math.degrees(f.yaw_pad_rad))
        truth = truth_of(ref.truth) if ref.truth else None
        if truth is not None:
            rel, yaw = truth
            row.update(truth_north_m=float(rel[0]), truth_east_m=float(rel[1]),
                       truth_down_m=float(rel[2]),
                       truth_yaw_deg=None if yaw is None else math.degrees(yaw))
            if s.valid and np.all(np.isfinite(pos)):
                row["error_m"] = float(np.linalg.norm(pos - rel))
                row["error_xy_m"] = float(np.hypot(*(pos[:2] - rel[:2])))
                if yaw is not None and s.yaw_pad_rad is not None:
                    row["yaw_error_deg"] = math.degrees(_wrap(s.yaw_pad_rad - yaw))
        out.append(row)
    return out


def _rms(values) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return None if not v else float(math.sqrt(sum(x * x for x in v) / len(v)))


def _round(x, n=4):
    return None if x is None else round(float(x), n)


def pipeline_summary(run: PipelineRun, table: list[dict]) -> dict:
    n = len(table)
    detected = sum(1 for r in table if r["detections"])
    posed = sum(1 for r in table if r["pose_x_m"] is not None)
    compute = [r["compute_ms"] for r in table]
    out = {
        "detector": run.spec.detector, "estimator": run.spec.estimator,
        "filter": run.spec.filter, "frames": n,
        "detection_rate": _round(detected / n if n else 0.0),
        "pose_rate": _round(posed / n if n else 0.0),
        "accepted": sum(1 for r in table if r["accepted"]),
        "compute_ms_median": _round(statistics.median(compute) if compute else None, 3),
        "compute_ms_p95": _round(float(np.percentile(compute, 95)) if compute else None, 3),
    }
    errors = [r["error_m"] for r in table if "error_m" in r]
    if any("truth_north_m" in r for r in table):
        out["rmse_m"] = _round(_rms(errors))
        out["rmse_xy_m"] = _round(_rms(r["error_xy_m"] for r in table if "error_xy_m" in r))
        out["yaw_rmse_deg"] = _round(_rms(r["yaw_error_deg"] for r in table
                                          if "yaw_error_deg" in r), 3)
        out["frames_with_error"] = len(errors)
    diffs = [max(abs(r["north_m"] - r["flight_north_m"]), abs(r["east_m"] - r["flight_east_m"]),
                 abs(r["down_m"] - r["flight_down_m"]))
             for r in table if "flight_north_m" in r and r["valid"] and r["flight_valid"]]
    if diffs:
        out["max_difference_from_flight_m"] = float(max(diffs))
        out["frames_compared_with_flight"] = len(diffs)
    return out


def summary(result: Replay, tables: dict[str, list[dict]]) -> dict:
    rec = result.recording
    first = next(iter(tables.values()))
    pipelines = {run.spec.label: pipeline_summary(run, tables[run.spec.label])
                 for run in result.runs}
    span = (first[-1]["t_s"] - first[0]["t_s"]) if len(first) > 1 else 0.0
    lat = [ms for _, ms in rec.latency]
    out = {
        "source": rec.name, "kind": rec.kind, "frames": len(first),
        "detection_rate": next(iter(pipelines.values()))["detection_rate"],
        "duration_s": _round(span, 3), "wall_s": _round(result.wall_s, 3),
        "realtime_factor": _round(span / result.wall_s if result.wall_s > 0 else None, 2),
        "offset_s": _round(result.offset_s, 4),
        "truth": rec.has_truth, "flight_plugins": rec.plugins,
        "latency_ms_median": _round(statistics.median(lat) if lat else None, 2),
        "latency_ms_max": _round(max(lat) if lat else None, 2),
        "pipelines": pipelines, "used": list(rec.used), "skipped": list(rec.skipped),
        "events": [{"t_s": e.t_s, "kind": e.kind, "state": e.state, "reason": e.reason}
                   for e in rec.events if e.kind != "summary"],
    }
    if result.alignment is not None:
        out["alignment"] = {"offset_s": result.alignment.offset_s,
                            "rms_deg": math.degrees(result.alignment.rms_rad),
                            "frames": result.alignment.frames}
    return out
