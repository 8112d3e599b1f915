"""The synthetic camera: pads and boards rendered by a camera model from a known pose."""
