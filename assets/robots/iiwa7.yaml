# KUKA LBR iiwa 7 R800 as the paper used it (a real robot). Schema: identify/io/robots.py.
name: iiwa7
description: KUKA LBR iiwa 7 R800, 7R redundant lightweight arm (SRS), the paper's real KUKA
units: {length: m, angle: deg}
joint_types: RRRRRRR
dh:  # [a, alpha, d, theta]
  - [0, -90, 0.340, 0]
  - [0, 90, 0, 0]
  - [0, 90, 0.400, 0]
  - [0, -90, 0, 0]
  - [0, -90, 0.400, 0]
  - [0, 90, 0, 0]
  - [0, 0, 0.126, 0]
joints:  # home, start, end = the paper's Table I
  - {name: j1, lower: -170, upper: 170, home: 90, start: -35, end: 105}
  - {name: j2, lower: -120, upper: 120, home: -90, start: -105, end: 35}
  - {name: j3, lower: -170, upper: 170, home: 0, start: -70, end: 70}
  - {name: j4, lower: -120, upper: 120, home: -90, start: -110, end: 30}
  - {name: j5, lower: -170, upper: 170, home: 0, start: -70, end: 70}
  - {name: j6, lower: -120, upper: 120, home: 90, start: -35, end: 105}
  - {name: j7, lower: -175, upper: 175, home: 0, start: -70, end: 70}
tracked_point: [0.005, 0, 0]
urdf: urdf/iiwa7.urdf
sources: |
  dh, joint_types: the paper's nominal table (../shared/data/faria2019/README.md). The
    iiwa7 URDF of ../shared/urdf (IFL-CAMP iiwa_stack) gives exactly this table, so
    its joint values are the table's.
  home: initial positions of the data set README (90 -90 0 -90 0 90 0).
  start, end: the paper's Table I; checked against the recording KUKA/jN.csv (within
    0.16 mm of the recorded ends).
  lower, upper: LBR iiwa 7 R800 axis ranges (A1, A3, A5 +-170, A2, A4, A6 +-120, A7
    +-175 deg), as in the iiwa7 URDF of ../shared/urdf.
  tracked_point: in frame 7 of the nominal; estimated from the paper's recording
    ([0.0050, -0.0002, 0.0000] m): the recorded point is only 5 mm off the last axis,
    so the last joint's arc is small; pass --tracked-point to simulate another.
  urdf: generated from the nominal by assets/robots/generate_urdfs.py (the ../shared
    iiwa7 URDF has no meshes).
