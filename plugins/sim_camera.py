"""Built-in plugin: the camera source ``sim`` (docs/sim.md).

``factory(spec, camera, *, link=None, scenario=None)``:

- ``link``: an open :class:`vlcli.mavlink.link.Link` to read SIM_STATE from (``vl land --sim``
  passes its own); without one, ``spec`` is a connection string opened here, e.g. a second
  ``vl sim --mavlink udpin:127.0.0.1:14551`` endpoint, or ArduPilot SITL's;
- ``scenario``: a :class:`vlcli.sim.scenario.Scenario` or a scenario YAML path, for the pad's
  placement and the camera's mount, rate, latency and blur (default: the default scenario);
- ``camera``: a :class:`vlcli.camera.CameraModel`, or ``None`` for the scenario's.
"""

from __future__ import annotations

from vlcli.hookspecs import hookimpl


def make_sim_camera(spec, camera=None, *, link=None, scenario=None, timeout_s: float = 10.0):
    from vlcli.mavlink.link import Link
    from vlcli.sim.camera_source import sim_camera_from_scenario
    from vlcli.sim.scenario import Scenario, load_scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    owns = link is None
    if owns:
        link = Link.open(str(spec), option="--camera", heartbeat_timeout_s=timeout_s)
    try:
        return sim_camera_from_scenario(link, scenario, camera=camera, owns_link=owns,
                                        timeout_s=timeout_s)
    except BaseException:
        if owns:
            link.close()
        raise


@hookimpl
def register_camera_sources(register):
    register("sim", make_sim_camera)
