"""`vl land`'s core: the landing loop, its state machine and what it reports (no typer, no rich)."""

# The highest vl land flies unless told otherwise (--max-height-m): the open-category ceiling of
# EASA and the FAA's Part 107, 120 m above the ground.
MAX_HEIGHT_M = 120.0

# A pad faster than this over ground counts as moving (its loss is followed along its path):
# servo's moving_mps by default, and the runner's and the state machine's verdict with any
# other controller.
PAD_MOVING_MPS = 0.3
