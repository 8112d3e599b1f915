"""The per-frame pipeline locate, land and replay share, and locate's front door."""
