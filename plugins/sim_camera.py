"""Built-in plugin: the sim camera source (issue 5). Registers nothing yet."""
