"""vl: vision-based precision landing and self-positioning for Pixhawk multirotors."""

__version__ = "0.1.0"
