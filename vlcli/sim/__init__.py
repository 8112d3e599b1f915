"""``vl sim``: a simulated ArduPilot Copter (dynamics, autopilot, MAVLink server) and its
camera source ``sim``. See docs/sim.md."""
