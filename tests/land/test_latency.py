"""The latency budget: stages that add up to the capture-to-message latency."""

import pytest

from vlcli.land.latency import LatencyBudget
from vlcli.mavlink.timesync import ClockFit


def test_the_stages_add_up_to_the_latency_and_the_link_and_clock_are_told_apart():
    b = LatencyBudget()
    for i, camera in enumerate((0.050, 0.060, 0.055)):
        t0 = 10.0 + i
        b.add(t_capture_s=t0, t_arrival_s=t0 + camera, t_loop_s=t0 + camera + 0.002,
              t_pipeline_end_s=t0 + camera + 0.018, t_sent_s=t0 + camera + 0.0185,
              render_s=0.030)
    m = b.medians_ms()
    assert m == pytest.approx({"camera": 55.0, "render": 30.0, "queue": 2.0, "pipeline": 16.0,
                               "send": 0.5})
    b.set_clock(ClockFit(0.0, 1.0, 0.0, 0.0, 0.0012, "timesync", 20))
    m = b.medians_ms()
    assert m["link_one_way"] == m["clock_uncertainty"] == 1.2
    text = b.text()
    assert text.startswith("camera 55 ms (render 30) + queue 2.0 + pipeline 16.0 + send 0.5")
    assert "link ~1.2 ms one way" in text and "±1.2 ms (timesync)" in text


def test_system_time_gives_no_link_figure_and_nothing_measured_says_nothing():
    b = LatencyBudget()
    assert b.text() is None and b.medians_ms() == {}
    b.set_clock(ClockFit(0.0, 1.0, 0.0, 0.0, 0.0005, "system_time", 3))
    assert "link_one_way" not in b.medians_ms()
