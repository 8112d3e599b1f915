"""Built-in plugin: the pose estimators ippe, lmve, joint, area, planar (issue 3). Registers nothing yet."""
