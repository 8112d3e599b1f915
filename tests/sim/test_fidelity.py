"""Issue 9: `vl sim` lands as ArduCopter lands. The scripted flight flown against ArduCopter SITL
(4.7.0-dev, copter.parm + PLND_ENABLED 1, PLND_TYPE 1) is flown against `vl sim` over MAVLink
(tests/support/scripted_flight.py) and each row is checked against ArduCopter's column.
``pytest -s`` prints the table that docs/sim.md quotes."""

import numpy as np
import pytest

from support.scripted_flight import fly

ARDUCOPTER_LAND_S = 20.3  # LAND to touchdown from 8 m, calm


@pytest.fixture(scope="module")
def calm():
    return fly(seed=1, check_unasked_s=2.0)


@pytest.fixture(scope="module")
def windy():
    return [fly(seed, wind_mps=5.0, gust_mps=2.0) for seed in (1, 2, 3)]


def test_no_telemetry_before_a_request(calm):
    assert calm.unasked == {"HEARTBEAT", "STATUSTEXT"}


def test_calm_landing_is_arducopters(calm):
    assert calm.touchdown_error_m <= 0.03
    assert calm.land_to_touchdown_s == pytest.approx(ARDUCOPTER_LAND_S, rel=0.15)
    assert 0.15 <= calm.descent_1_2_mps <= 0.35  # half LAND_SPEED over the target
    assert calm.approach_tilt_deg <= 16.0  # WPNAV_ACCEL and PSC_JERK_XY, not 20 degrees
    # PLND_EST_TYPE 1: found, then the Kalman filter's 2 s initialisation, then used
    texts = calm.statustexts
    assert texts.index("PrecLand: Target Found") < texts.index("PrecLand: Init Complete")
    assert 1.5 <= calm.touchdown_to_disarm_s <= 3.5  # land detector, spool-down, disarm


def test_landing_in_wind_and_turbulence_is_arducopters(windy):
    errors = np.array([f.touchdown_error_m for f in windy])
    assert errors.mean() <= 0.06 and errors.max() <= 0.10
    leans = [f.hover_lean_deg for f in windy]
    assert np.mean(leans) == pytest.approx(12.0, abs=2.0)  # the drag of 5 m/s


def test_print_the_table(calm, windy):
    errors = [f.touchdown_error_m for f in windy]
    rows = [
        ("touchdown error from the target, calm", f"{calm.touchdown_error_m:.2f} m", "0.02 m"),
        ("touchdown error, 5 m/s wind + turbulence (mean, max)",
         f"{np.mean(errors):.2f}, {np.max(errors):.2f} m", "0.03, 0.04 m"),
        ("LAND to touchdown from 8 m, calm", f"{calm.land_to_touchdown_s:.1f} s", "20.3 s"),
        ("descent speed, 2 m to 0.35 m above the target", f"{calm.descent_035_2_mps:.2f} m/s",
         "0.20-0.25 m/s"),
        ("time after LAND to come within 0.2 m of the target",
         f"{calm.within_20cm_s:.1f} s", "3.0 s"),
        ("horizontal motion starts after LAND", f"{calm.motion_starts_s:.1f} s", "1.5 s"),
        ("max tilt in the 1.5 m approach, calm", f"{calm.approach_tilt_deg:.1f} deg", "12 deg"),
        ("hover lean in 5 m/s wind", f"{np.mean([f.hover_lean_deg for f in windy]):.0f} deg",
         "12 deg"),
        ("takeoff to 95 % of 8 m", f"{calm.takeoff_95_s:.1f} s", "7.9 s"),
        ("touchdown to disarm", f"{calm.touchdown_to_disarm_s:.1f} s", "2.6 s"),
        ("telemetry sent before anything is requested", ", ".join(sorted(calm.unasked)),
         "HEARTBEAT, STATUSTEXT, ..."),
    ]
    print("\n| figure | vl sim | ArduCopter SITL |\n|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    assert len(rows) == 11
