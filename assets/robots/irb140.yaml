# ABB IRB 140 as the paper used it (simulated in V-REP). Schema: identify/io/robots.py.
name: irb140
description: ABB IRB 140, 6R industrial arm (810 mm reach), the paper's simulated ABB
units: {length: m, angle: deg}
joint_types: RRRRRR
dh:  # [a, alpha, d, theta], standard DH
  - [0.070, 90, 0.352, 0]
  - [0.360, 0, 0, 90]
  - [0, 90, 0, 0]
  - [0, -90, 0.380, 0]
  - [0, 90, 0, 0]
  - [0, 0, 0.065, 0]
joints:  # limits; home, start, end = the paper's Table I (initial, start, end)
  - {name: j1, lower: -180, upper: 180, home: 0, start: -90, end: 90}
  - {name: j2, lower: -110, upper: 90, home: 0, start: -60, end: 60}
  - {name: j3, lower: -50, upper: 230, home: 0, start: -30, end: 90}
  - {name: j4, lower: -200, upper: 200, home: 0, start: -90, end: 90}
  - {name: j5, lower: -115, upper: 115, home: 0, start: -90, end: 90}
  - {name: j6, lower: -400, upper: 400, home: 0, start: -90, end: 90}
tracked_point: [0.1, 0, 0]
urdf: urdf/irb140.urdf
sources: |
  dh, joint_types: the paper's nominal table (../shared/data/faria2019/README.md,
    "Nominal DH"; the paper checked its V-REP model against the maker's documentation).
  home: initial positions of the data set README (0 0 0 0 0 0). Table I's initial row
    is partly lost in our copy of the paper; the README is the data set's own record.
  start, end: the paper's Table I. Checked against the paper's recording ABB/jN.csv:
    the nominal forward kinematics at start and end lands within 11 mm of the first
    and last recorded points (the simulator's settling), the reversed order 0.2-1.1 m away.
  lower, upper: IRB 140 product specification working ranges as commonly quoted
    (axis 1 +-180, 2 +110/-90, 3 +50/-230, 4 +-200, 5 +-115, 6 +-400 deg; not checked
    against a copy of the document here). Axes 2 and 3 are negated, taking ABB's positive
    direction about +y0 (arm forward/down) against the nominal's z1 = z2 = -y0; so
    negated, Table I's sweeps lie inside the ranges (unnegated, joint 3's 90 would not).
  tracked_point: in frame 6 of the nominal; estimated from the paper's recording (the
    point common to all six sweeps, [0.1003, 0.0000, -0.0002] m), rounded to 1 mm.
  urdf: generated from the nominal by assets/robots/generate_urdfs.py (simple geometry).
