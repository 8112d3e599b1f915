vl_pad: 1
name: aruco-single
description: One 200 mm 6x6 ArUco marker
dictionary: 6x6_250
markers:
  - {id: 0, size_mm: 200, center_mm: [0, 0]}
