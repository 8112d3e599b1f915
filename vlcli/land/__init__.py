"""`vl land`'s core: the landing loop, its state machine and what it reports (no typer, no rich)."""

# The highest vl land flies unless told otherwise (--max-height-m): the open-category ceiling of
# EASA and the FAA's Part 107, 120 m above the ground.
MAX_HEIGHT_M = 120.0
