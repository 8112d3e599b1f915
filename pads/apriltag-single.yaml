vl_pad: 1
name: apriltag-single
description: One 200 mm AprilTag 36h11 marker
dictionary: apriltag_36h11
markers:
  - {id: 0, size_mm: 200, center_mm: [0, 0]}
