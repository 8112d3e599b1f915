# Seed 002's landing pad: eight distinct 6x6 ArUco markers of 29-135 mm inside a circle of
# radius 700 mm. The 29 mm marker (id 164) is nested at the centre of the 120 mm marker
# (id 246, whose central cells are black so the nesting leaves it decodable). From ~5 m the
# big markers are seen; over the centre the 120 mm marker fills the view from ~0.35 m and the
# 29 mm one from ~0.15 m down to ~4 cm.
vl_pad: 1
name: aruco-8
description: Seed 002 pad, eight 6x6 ArUco markers in a 700 mm-radius circle
dictionary: 6x6_250
extent_mm: [1420, 1420]
rings:
  - {center_mm: [0, 0], radius_mm: 700, width_mm: 20}
markers:
  - {id: 246, size_mm: 120, center_mm: [0, 0]}
  - {id: 164, size_mm: 29, center_mm: [0, 0], nested_in: 246, quiet_zone_mm: 2}
  - {id: 1, size_mm: 135, center_mm: [0, 380]}
  - {id: 2, size_mm: 110, center_mm: [329.1, 190]}
  - {id: 3, size_mm: 90, center_mm: [329.1, -190]}
  - {id: 4, size_mm: 70, center_mm: [0, -380]}
  - {id: 6, size_mm: 55, center_mm: [-329.1, -190]}
  - {id: 7, size_mm: 40, center_mm: [-329.1, 190]}
