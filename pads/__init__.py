"""vl's built-in pad files (YAML, see docs/pads.md); registered by the ``vl_plugins.pads`` plugin."""
