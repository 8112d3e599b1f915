"""Built-in plugin: the aruco detector (issue 3). Registers nothing yet."""
