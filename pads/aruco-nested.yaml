# Beyond the seeds: four 6x6 ArUco markers nested recursively (after fractal ArUco markers),
# each 0.2417 of the edge of the one around it, each outer one with black central cells.
# Seen whole by a 90-degree camera over the centre: the 1000 mm marker from ~20 m to ~2.6 m,
# 241.7 mm from ~5 m to ~0.6 m, 58.4 mm from ~1.2 m to ~0.15 m, 14.1 mm from ~0.3 m to ~4 cm.
vl_pad: 1
name: aruco-nested
description: Four 6x6 ArUco markers nested recursively, 20 m down to 5 cm
dictionary: 6x6_250
markers:
  - {id: 5, size_mm: 1000, center_mm: [0, 0]}
  - {id: 21, size_mm: 241.7, center_mm: [0, 0], nested_in: 5, quiet_zone_mm: 16}
  - {id: 55, size_mm: 58.4, center_mm: [0, 0], nested_in: 21, quiet_zone_mm: 3.9}
  - {id: 164, size_mm: 14.1, center_mm: [0, 0], nested_in: 55, quiet_zone_mm: 0.95}
