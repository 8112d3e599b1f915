"""The MAVLink edge: connections, the companion link ``vl land`` uses, ArduPilot facts."""
