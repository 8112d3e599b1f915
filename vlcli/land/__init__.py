"""`vl land`'s core: the landing loop, its state machine and what it reports (no typer, no rich)."""
