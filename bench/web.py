"""What `vl land --web` costs the landing loop: the loop's per-frame time (Runner's frame
handling: the sinks, the pipeline, the controller, the MAVLink send, wall clock; without the
simulated time the lockstep clock lets pass for the pipeline's modelled charge) in the same
`vl land --sim` flight without --web (the baseline) and with --web and three clients
watching (each reads the stream and polls /state as the page does; one reads its stream
slowly, 2 KB every 20 ms), from one run. The clients run in a process of their own at the
lowest priority (nice 19): in the field they are a laptop's browser, not the companion's load.

    python bench/web.py [--rounds 1] [--speedup max] [--start-height-m 5]

The flights alternate (without, with, without, with...) so that the machine's load falls on
both alike. Each frame's time is given as wall time (what the loop waited, the server's threads
competing for the cores and the GIL included) and as the loop thread's CPU time (its own work:
steady on a loaded machine, where the wall time is mostly the other processes' turn).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
import sys
import tempfile
import time
from pathlib import Path


def clients(url: str, stop, out) -> None:
    """Three page-like clients: the stream and /state at 4 Hz each; the third reads its
    stream slowly. Puts {client: images received} on ``out`` when ``stop`` is set."""
    import os
    import socket
    import threading
    import urllib.request

    os.nice(19)  # a laptop's browser in real life: not the companion's load
    counts = {}

    def one(name: str, slow: bool) -> None:
        host, port = url.split("/")[2].split(":")
        sock = socket.create_connection((host, int(port)))
        if slow:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.sendall(b"GET /stream.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
        sock.settimeout(0.5)
        images, tail, next_state = 0, b"", 0.0
        while not stop.is_set():
            try:
                data = sock.recv(2048 if slow else 1 << 16)
            except socket.timeout:
                data = b""
            chunk = tail + data
            images += chunk.count(b"Content-Type: image/jpeg")
            tail = chunk[-40:]
            if time.monotonic() >= next_state:
                next_state = time.monotonic() + 0.25
                try:
                    urllib.request.urlopen(url + "state", timeout=2).read()
                except OSError:
                    pass
            if slow:
                time.sleep(0.02)
        sock.close()
        counts[name] = images

    threads = [threading.Thread(target=one, args=(f"client {i + 1}" + (" (slow)" if i == 2
                                                                       else ""), i == 2))
               for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    out.put(counts)


def flight(web: bool, speedup: str, start_height_m: float) -> tuple[list[float], dict]:
    """One flight: the loop's per-frame wall times (s), and the clients' image counts."""
    from vlcli.land.clock import LockstepClock
    from vlcli.land.events import NullSink
    from vlcli.land.request import LandRequest, land
    from vlcli.land.runner import Runner

    times: list[tuple[float, float]] = []  # (wall, the loop thread's CPU) per frame
    charged = [0.0, 0.0]
    original, charge = Runner._handle_frame, LockstepClock.charge

    def timed(self, frame):
        charged[:] = [0.0, 0.0]
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            return original(self, frame)
        finally:
            times.append((time.perf_counter() - t0 - charged[0],
                          time.thread_time() - c0 - charged[1]))

    def timed_charge(self, dt_s):  # the simulator's time passing: not the loop's work
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            return charge(self, dt_s)
        finally:
            charged[0] += time.perf_counter() - t0
            charged[1] += time.thread_time() - c0

    ctx = mp.get_context("spawn")
    stop, out, proc = ctx.Event(), ctx.Queue(), None

    def notice(line: str) -> None:
        nonlocal proc
        if line.startswith("web view: http") and proc is None:
            proc = ctx.Process(target=clients, args=(line.split()[2], stop, out), daemon=True)
            proc.start()

    import vlcli.web.server as server_module
    from vlcli.web import stream_image
    from vlcli.web.view import LiveView

    in_view = [0.0]
    web_cpu = [0.0, 0.0]  # the server's thread, the encoder's (cv2's own workers aside)
    serve, encode = server_module.WebServer._serve, stream_image.stream_jpeg

    def timed_serve(self):
        c0 = time.thread_time()
        try:
            return serve(self)
        finally:
            web_cpu[0] += time.thread_time() - c0

    def timed_encode(*a, **k):
        c0 = time.thread_time()
        try:
            return encode(*a, **k)
        finally:
            web_cpu[1] += time.thread_time() - c0
    methods = {name: getattr(LiveView, name) for name in ("event", "status", "frame",
                                                          "record")}

    def timed_sink(method):
        def call(self, *args):
            t0 = time.thread_time()
            try:
                return method(self, *args)
            finally:
                in_view[0] += time.thread_time() - t0
        return call

    with tempfile.TemporaryDirectory() as tmp:
        request = LandRequest(sim=True, speedup=speedup, start_height_m=start_height_m,
                              log_dir=Path(tmp) / "run", web="127.0.0.1:0" if web else None)
        Runner._handle_frame, LockstepClock.charge = timed, timed_charge
        for name, method in methods.items():
            setattr(LiveView, name, timed_sink(method))
        server_module.WebServer._serve, stream_image.stream_jpeg = timed_serve, timed_encode
        p0, m0, w0 = time.process_time(), time.thread_time(), time.perf_counter()
        try:
            summary = land(request, lambda recorder: NullSink(), notice=notice)
            # the other threads' CPU: the simulator's, the recorder's, the web view's
            others_s = (time.process_time() - p0) - (time.thread_time() - m0)
            wall_s = time.perf_counter() - w0
        finally:
            server_module.WebServer._serve, stream_image.stream_jpeg = serve, encode
            Runner._handle_frame, LockstepClock.charge = original, charge
            for name, method in methods.items():
                setattr(LiveView, name, method)
    counts = {"sink_s": in_view[0], "others_s": others_s, "web_cpu": tuple(web_cpu),
              "wall_s": wall_s}
    if proc is not None:
        stop.set()
        counts.update(out.get(timeout=30))
        proc.join(timeout=30)
    if not summary["landed"]:
        sys.exit(f"the flight did not land: {summary['outcome']}")
    return times[1:], counts  # the first frame is handled before the loop


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--speedup", default="max", help="simulated seconds per second (or max)")
    ap.add_argument("--start-height-m", type=float, default=5.0)
    args = ap.parse_args()
    runs = {False: [], True: []}
    seen, sink_s, others, flights = {}, 0.0, {False: 0.0, True: 0.0}, []
    web_cpu, web_wall = [0.0, 0.0], 0.0
    for _ in range(args.rounds):
        for web in (False, True):
            times, counts = flight(web, args.speedup, args.start_height_m)
            runs[web] += times
            flights.append((web, statistics.median(1e3 * w for w, _ in times),
                            statistics.median(1e3 * c for _, c in times)))
            others[web] += counts.pop("others_s")
            cpu, wall = counts.pop("web_cpu"), counts.pop("wall_s")
            if web:
                web_cpu[0] += cpu[0]
                web_cpu[1] += cpu[1]
                web_wall += wall
            sink_s += counts.pop("sink_s") if web else 0.0
            counts.pop("sink_s", None)
            for k, v in counts.items():
                seen[k] = seen.get(k, 0) + v
    print(f"vl land --sim, seed 1, 1280x720, --speedup {args.speedup}, "
          f"{args.rounds} round(s); the loop's time per frame, ms:")
    print(f"{'':30} {'frames':>7} {'wall median':>12} {'mean':>7} {'p95':>7} "
          f"{'CPU median':>11} {'mean':>7}")
    for web, label in ((False, "without --web (baseline)"),
                       (True, "--web, 3 clients (1 slow)")):
        wall = sorted(1e3 * w for w, _ in runs[web])
        cpu = [1e3 * c for _, c in runs[web]]
        print(f"{label:30} {len(wall):7d} {statistics.median(wall):12.2f} "
              f"{statistics.fmean(wall):7.2f} {wall[int(0.95 * (len(wall) - 1))]:7.2f} "
              f"{statistics.median(cpu):11.2f} {statistics.fmean(cpu):7.2f}")
    for k, name in ((0, "wall"), (1, "CPU (the loop thread's)")):
        base = [x[k] for x in runs[False]]
        web = [x[k] for x in runs[True]]
        rise = 1e3 * (statistics.median(web) - statistics.median(base))
        rise_mean = 1e3 * (statistics.fmean(web) - statistics.fmean(base))
        print(f"rise with --web, {name}: median {rise:+.2f} ms, mean {rise_mean:+.2f} ms a "
              f"frame ({statistics.median(web) / statistics.median(base):.3f}x the baseline)")
    print(f"of which the loop spent in the web view's sink calls: "
          f"{1e6 * sink_s / len(runs[True]):.1f} us CPU a frame (mean)")
    extra = 1e3 * (others[True] / len(runs[True]) - others[False] / len(runs[False]))
    print(f"the process's other threads (simulator, recorder; the web view's server and "
          f"encoder) used {extra:+.2f} ms CPU a frame more with --web")
    print(f"the web view's threads: the server {1e3 * web_cpu[0] / web_wall:.0f} ms and the "
          f"encoder {1e3 * web_cpu[1] / web_wall:.0f} ms CPU a second of flight (wall)")
    print("each flight's median, wall / CPU ms: " + ", ".join(
        f"{'web' if web else 'base'} {w:.1f} / {c:.2f}" for web, w, c in flights))
    print("images each client received: " + ", ".join(f"{k} {v}" for k, v in seen.items()))


if __name__ == "__main__":
    main()
