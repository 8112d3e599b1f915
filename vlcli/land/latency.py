"""Where the time goes between a frame's capture and the MAVLink message that used it, stage by
stage, so that the latency vl reports (and the PLND_LAG it advises) can be read.

Every stage is measured on the vehicle's clock (the TIMESYNC fit on a real link; the simulated
clock in lockstep), one figure per frame that was sent on:

- ``camera``: capture -> the frame reached vl: the camera's own latency (``--source sim``: the
  modelled camera latency; a render that takes longer shows here);
- ``render``: ``--source sim`` only, the render's wall time (inside ``camera``: it runs on the
  camera's thread while the modelled latency passes);
- ``queue``: the frame reached vl -> the landing loop took it;
- ``pipeline``: detection, pose, filter (in lockstep, the modelled time charged per frame);
- ``send``: the pipeline's end -> the message sent (controller, target, the link's send).

``camera + queue + pipeline + send`` is the capture-to-message latency. Two more are for the
record, not in the sum: ``link``, the one-way delay to the vehicle (half the best TIMESYNC
round trip), which the autopilot's lag (PLND_LAG) has to cover too, and ``clock``, the
uncertainty of the vehicle-clock mapping itself, the error bar of every figure here.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

STAGES = ("camera", "render", "queue", "pipeline", "send")
SUMMED = ("camera", "queue", "pipeline", "send")


@dataclass
class LatencyBudget:
    stages_s: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    link_s: float | None = None
    clock_s: float | None = None
    clock_source: str | None = None

    def add(self, *, t_capture_s: float, t_arrival_s: float, t_loop_s: float,
            t_pipeline_end_s: float, t_sent_s: float, render_s: float | None = None) -> None:
        s = self.stages_s
        s["camera"].append(t_arrival_s - t_capture_s)
        s["queue"].append(t_loop_s - t_arrival_s)
        s["pipeline"].append(t_pipeline_end_s - t_loop_s)
        s["send"].append(t_sent_s - t_pipeline_end_s)
        if render_s is not None:
            s["render"].append(render_s)

    def set_clock(self, fit) -> None:
        """The link and clock figures from the link's clock fit (vlcli.mavlink.timesync)."""
        if fit is None:
            return
        self.clock_s = fit.uncertainty_s
        self.clock_source = fit.source
        if fit.source == "timesync":
            self.link_s = fit.uncertainty_s

    def medians_ms(self) -> dict[str, float]:
        """Median per stage, ms (stages without figures left out), with link and clock."""
        out = {name: round(statistics.median(v) * 1000, 2)
               for name, v in self.stages_s.items() if v}
        if self.link_s is not None:
            out["link_one_way"] = round(self.link_s * 1000, 2)
        if self.clock_s is not None:
            out["clock_uncertainty"] = round(self.clock_s * 1000, 2)
        return out

    def text(self) -> str | None:
        """``camera 52 ms (render 18) + queue 0 + pipeline 16 + send 0.3; link ~1 ms one way,
        vehicle clock ±1 ms (timesync)``, or None without figures."""
        m = self.medians_ms()
        if "camera" not in m:
            return None
        camera = f"camera {m['camera']:.0f} ms" + (
            f" (render {m['render']:.0f})" if "render" in m else "")
        parts = [camera] + [f"{name} {m[name]:.1f}" for name in SUMMED[1:]]
        tail = []
        if "link_one_way" in m:
            tail.append(f"link ~{m['link_one_way']:.1f} ms one way (half the TIMESYNC "
                        "round trip)")
        if "clock_uncertainty" in m:
            tail.append(f"vehicle clock ±{m['clock_uncertainty']:.1f} ms "
                        f"({self.clock_source})")
        return " + ".join(parts) + ("; " + ", ".join(tail) if tail else "")
