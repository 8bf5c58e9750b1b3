# dhscope session (format: sessions/README.md). Open it with: dhscope serve <this file>
# Units are in the key names: _deg degrees, _mm millimetres, points_m metres.
# Paths are relative to this file's folder and must stay inside it.
dhscope_session: 1
name: iiwa7
description: |
  KUKA LBR iiwa 7 R800 (SRS, 7R), simulated. Every pair intersects: no free d,
  only the sign of each common normal (try sign rule paper vs nominal).
source:
  robot: iiwa7
units: auto
conventions:
  preset: recommended
  sign_rule: nominal
  parallel_origin: nominal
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
