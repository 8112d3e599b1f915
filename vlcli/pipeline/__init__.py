"""The per-frame pipeline locate, land and replay share (pipeline.py), and locate's front door."""
