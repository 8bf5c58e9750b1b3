# dhscope session (format: sessions/README.md). Open it with: dhscope serve <this file>
# Units are in the key names: _deg degrees, _mm millimetres, points_m metres.
# Paths are relative to this file's folder and must stay inside it.
dhscope_session: 1
name: ur3-paper
description: |
  UR3, simulated, identified with the paper's rules exactly (preset paper): the
  rows of its Table II, with d2 = 112 mm and row 5 turned by 180 deg
  (alpha5 = -90 and theta5 = -180 deg, against the nominal 90 and 0).
source:
  robot: ur3
units: auto
conventions:
  preset: paper
  sign_rule: paper
  parallel_origin: paper
  circle_fit: algebraic
  direction_rule: paper
  tolerance_mode: raw
  raw_tolerance: 0.001
  angle_tolerance_deg: 0.5
  distance_tolerance_mm: 0.5
  intersection: paper
  base_frame: identity
  prismatic_axis: measured
  copy_previous_x: true
  orthonormal_frames: false
  refine: false
  robust_loss: linear
simulation:
  samples: 200
  noise_mm: 0.05
  seed: 0
  ranges: protocol
