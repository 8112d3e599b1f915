"""Built-in plugin: the nested-squares detector (issue 3). Registers nothing yet."""
