"""vl's built-in plugins, each module registered through the ``vl`` entry-point group."""
