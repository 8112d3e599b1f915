"""MAVProxy (PyPI) flies `vl sim` as a user at its prompt does against ArduPilot SITL: `mode
guided`, `arm throttle`, `takeoff 5`, `mode land`, its commands typed on its standard input
one at a time once the vehicle has done the last one."""

import subprocess
import sys
import time

TAKEOFF_M = 5.0


def wait_for(cond, timeout_s, what, mavproxy):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return
        if mavproxy.poll() is not None:
            break
        time.sleep(0.05)
    mavproxy.kill()
    out = mavproxy.communicate()[0]
    raise AssertionError(f"no {what} within {timeout_s} s; MAVProxy said:\n{out[-3000:]}")


def test_mavproxy_arms_takes_off_and_lands(start_sim, tmp_path):
    server = start_sim(speedup=4.0)
    v = server.vehicle
    _, host, port = server.endpoints[0].address.split(":")
    mavproxy = subprocess.Popen(
        [sys.executable, "-m", "MAVProxy.mavproxy", "--master", f"tcp:{host}:{port}",
         "--default-modules", "arm,mode,cmdlong,param,misc", "--state-basedir", str(tmp_path)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=tmp_path)

    def type_(command):
        mavproxy.stdin.write(command + "\n")
        mavproxy.stdin.flush()

    try:
        wait_for(lambda: v.ekf_ready and v.position_ok and server.endpoints[0].received > 20,
                 30, "EKF and MAVProxy's streams", mavproxy)
        type_("mode guided")
        wait_for(lambda: v.mode == 4, 10, "GUIDED", mavproxy)
        type_("arm throttle")
        wait_for(lambda: v.armed, 10, "arming", mavproxy)
        type_(f"takeoff {TAKEOFF_M:g}")
        wait_for(lambda: -v.state.p_ned_m[2] > TAKEOFF_M - 0.1, 30, "5 m", mavproxy)
        type_("mode land")
        wait_for(lambda: not v.armed, 40, "the landing and the disarm", mavproxy)
        time.sleep(1.5)  # a few heartbeats more, for MAVProxy to see the disarm
        type_("exit")
        out = mavproxy.communicate(timeout=20)[0]
    finally:
        if mavproxy.poll() is None:
            mavproxy.kill()
            mavproxy.communicate()
    # what MAVProxy itself saw: its commands acknowledged, the vehicle's own messages
    for line in ("Got COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", "ARMED", "DISARMED", "Arming motors",
                 "Disarming motors"):
        assert line in out, (line, out[-3000:])
    touchdown, *settling = v.body.touchdowns
    assert touchdown["speed_mps"] < 1.0
    assert all(t["speed_mps"] < 0.05 for t in settling)  # at most the legs settling, no bounce
    assert abs(touchdown["p_ned_m"][0]) < 0.5 and abs(touchdown["p_ned_m"][1]) < 0.5
    assert v.land_complete and v.mode == 9  # LAND, disarmed by itself on the ground
