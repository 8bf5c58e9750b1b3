# dhscope session (format: sessions/README.md). Open it with: dhscope serve <this file>
# Units are in the key names: _deg degrees, _mm millimetres, points_m metres.
# Paths are relative to this file's folder and must stay inside it.
dhscope_session: 1
name: ur3-parallel
description: |
  UR3, simulated. Recommended conventions, except where the common normal of a
  parallel pair sits: the paper's rule (through the previous joint's circle
  centre) puts d2 = 112 mm where the nominal has 0, and d4 = 0 where it has
  112 mm, with the same forward kinematics. Set parallel_origin back to nominal
  to see the tables agree.
source:
  robot: ur3
units: auto
conventions:
  preset: recommended
  sign_rule: nominal
  parallel_origin: paper
  circle_fit: algebraic
  direction_rule: robust
  tolerance_mode: metric
  raw_tolerance: 0.001
  angle_tolerance_deg: 0.5
  distance_tolerance_mm: 0.5
  intersection: foot
  base_frame: computed
  prismatic_axis: through-next
  copy_previous_x: false
  orthonormal_frames: true
  refine: true
  robust_loss: linear
simulation:
  samples: 200
  noise_mm: 0.05
  seed: 0
  ranges: protocol
