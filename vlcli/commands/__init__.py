"""One module per ``vl`` subcommand; each has ``register(app)`` adding its command."""
