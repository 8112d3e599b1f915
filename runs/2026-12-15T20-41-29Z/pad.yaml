# vl pad file (docs/pads.md). Lengths in millimetres, angles in degrees.
# aruco-8: 6X6_250, markers (id edge mm): #246 120, #164 29, #1 135, #2 110, #3 90, #4 70, #6 55, #7 40
vl_pad: 1
name: aruco-8
description: Seed 002 pad, eight 6x6 ArUco markers in a 700 mm-radius circle
extent_mm:
- 1420.0
- 1420.0
markers:
- id: 246
  dictionary: DICT_6X6_250
  size_mm: 120.0
  center_mm:
  - 0.0
  - 0.0
  rotation_deg: 0.0
  quiet_zone_mm: 15.0
- id: 164
  dictionary: DICT_6X6_250
  size_mm: 29.0
  center_mm:
  - 0.0
  - 0.0
  rotation_deg: 0.0
  quiet_zone_mm: 2.0
  nested_in: 246
- id: 1
  dictionary: DICT_6X6_250
  size_mm: 135.0
  center_mm:
  - 0.0
  - 380.0
  rotation_deg: 0.0
  quiet_zone_mm: 16.875
- id: 2
  dictionary: DICT_6X6_250
  size_mm: 110.0
  center_mm:
  - 329.1
  - 190.0
  rotation_deg: 0.0
  quiet_zone_mm: 13.75
- id: 3
  dictionary: DICT_6X6_250
  size_mm: 90.0
  center_mm:
  - 329.1
  - -190.0
  rotation_deg: 0.0
  quiet_zone_mm: 11.25
- id: 4
  dictionary: DICT_6X6_250
  size_mm: 70.0
  center_mm:
  - 0.0
  - -380.0
  rotation_deg: 0.0
  quiet_zone_mm: 8.75
- id: 6
  dictionary: DICT_6X6_250
  size_mm: 55.0
  center_mm:
  - -329.1
  - -190.0
  rotation_deg: 0.0
  quiet_zone_mm: 6.875
- id: 7
  dictionary: DICT_6X6_250
  size_mm: 40.0
  center_mm:
  - -329.1
  - 190.0
  rotation_deg: 0.0
  quiet_zone_mm: 5.0
rings:
- center_mm:
  - 0.0
  - 0.0
  radius_mm: 700.0
  width_mm: 20.0
