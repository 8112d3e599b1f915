"""``python land_sim_until_killed.py LOG_DIR``: a whole `vl land --sim` landing from 5 m,
recorded into LOG_DIR, for the test that kills it mid-descent."""

from __future__ import annotations

import sys


def main(log_dir: str) -> None:
    from vlcli.land.events import Sinks
    from vlcli.land.recorder import Recorder
    from vlcli.land.sim_run import land_sim
    from vlcli.sim.scenario import load_scenario

    scenario = load_scenario(None, {"seed": 3})
    recorder = Recorder(log_dir, config={"seed": 3, "start_height_m": 5.0}, sim=True)
    try:
        land_sim(scenario, Sinks(recorder), start_height_m=5.0)
    finally:
        recorder.close()


if __name__ == "__main__":
    main(sys.argv[1])
