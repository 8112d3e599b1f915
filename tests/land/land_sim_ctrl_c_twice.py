"""``python land_sim_ctrl_c_twice.py LOG_DIR``: a recorded `vl land --sim` landing that gets
SIGINT once it descends, and a second SIGINT while vl is stopping, for the test that the
second one exits at once."""

from __future__ import annotations

import os
import signal
import sys


def main(log_dir: str) -> None:
    from vlcli.land import interrupt
    from vlcli.land.events import NullSink, Sinks
    from vlcli.land.recorder import Recorder
    from vlcli.land.sim_run import land_sim
    from vlcli.sim.scenario import load_scenario

    class CtrlC(NullSink):
        def event(self, event):
            if event.state == "descend" or event.kind == "abort":
                os.kill(os.getpid(), signal.SIGINT)

    scenario = load_scenario(None, {"seed": 2, "camera.width_px": 640,
                                    "camera.height_px": 360})
    with interrupt.handlers():
        recorder = Recorder(log_dir, config={"seed": 2}, sim=True)
        try:
            land_sim(scenario, Sinks(recorder, CtrlC()), start_height_m=5.0)
        finally:
            recorder.close()


if __name__ == "__main__":
    main(sys.argv[1])
