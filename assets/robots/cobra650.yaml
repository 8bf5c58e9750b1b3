# Omron Adept Cobra 650 SCARA as the paper used it (simulated in V-REP). Schema: identify/io/robots.py.
name: cobra650
description: Omron Adept Cobra 650, RRPR SCARA (650 mm reach), the paper's simulated COBRA
units: {length: m, angle: deg}
joint_types: RRPR
dh:  # [a, alpha, d, theta]
  - [0.400, 0, 0.205, 0]
  - [0.250, 0, 0, 0]
  - [0, 0, 0, 0]
  - [0, 0, 0, 0]
joints:  # joint 3 is prismatic: its values are lengths (m); Table I gives them in mm
  - {name: j1, lower: -105, upper: 105, home: 0, start: -115, end: 115}
  - {name: j2, lower: -157.5, upper: 157.5, home: 0, start: -135, end: 135}
  - {name: j3, lower: -0.210, upper: 0, home: 0, start: -0.200, end: 0}
  - {name: j4, lower: -360, upper: 360, home: 0, start: -160, end: 160}
tracked_offsets: {3: [0.1, 0, 0]}
tracked_point: [0.1, 0, 0]
urdf: urdf/cobra650.urdf
sources: |
  dh, joint_types: the paper's nominal table (../shared/data/faria2019/README.md).
  home: initial positions of the data set README (0 0 0 0).
  start, end: the paper's Table I (joint 3 in mm there: -200 to 0). Checked against the
    recording COBRA/jN.csv: within 12.5 mm of the recorded ends.
  lower, upper: Cobra 650 datasheet ranges as commonly quoted (joint 1 +-105, joint 2
    +-157.5, joint 4 +-360 deg, joint 3 a 210 mm stroke, downwards from its top); not
    checked against a copy of the document here. Table I's joint 1 sweep (+-115 deg) is
    wider than that range: the simulated model allowed it, the protocol is kept as printed.
  tracked_offsets: the data set README: the tracked point is 0.1 m from the flange along
    base x, so joint 3's line is 0.1 m off the joint 3/4 axis; subtract [0.1, 0, 0].
  tracked_point: in frame 4 of the nominal: the same 0.1 m along x4 (x4 = base x at
    home); the recording gives [0.1000, 0.0004, 0.0000] m.
  urdf: generated from the nominal by assets/robots/generate_urdfs.py (simple geometry).
