# Seed 001's marker: concentric squares of alternating colour, each a quarter the area of the
# one around it (half the edge), outermost black. The white square in the top-right corner of
# the outer black band makes yaw unambiguous (the pattern alone repeats every 90 degrees).
vl_pad: 1
name: nested-squares
description: Seed 001 nested-squares marker with an orientation cue
nested_squares:
  - center_mm: [0, 0]
    sizes_mm: [640, 320, 160, 80, 40, 20]
    cue: {center_mm: [240, 240], size_mm: 80}
