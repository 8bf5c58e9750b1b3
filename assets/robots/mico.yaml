# Kinova MICO (6 DOF, curved wrist) as the paper used it (simulated in V-REP). Schema: identify/io/robots.py.
name: mico
description: Kinova MICO, 6R assistive arm with a curved (60 deg) wrist, the paper's simulated MICO
units: {length: m, angle: deg}
joint_types: RRRRRR
dh:  # [a, alpha, d, theta]; s = sin30/sin60 = 0.5773502691896257
  - [0, -90, 0.2755, 0]
  - [0.2900, 180, 0, -90]
  - [0, 90, -0.007, -90]
  - [0, -60, -0.16608165494695126, 0]   # -(0.1233 + 0.0741 s)
  - [0, -60, -0.08556330989390253, 0]   # -s (0.0741 + 0.0741)
  - [0, 0, -0.04278165494695126, 0]     # -(0 + 0.0741 s)
joints:  # in the nominal's joint values: Table I's readings minus 180 deg
  - {name: j1, lower: -360, upper: 360, home: 0, start: -90, end: 90}
  - {name: j2, lower: -133, upper: 133, home: 90, start: 0, end: 90}
  - {name: j3, lower: -161, upper: 161, home: 90, start: -90, end: 90}
  - {name: j4, lower: -360, upper: 360, home: 0, start: -90, end: 90}
  - {name: j5, lower: -360, upper: 360, home: 0, start: -90, end: 90}
  - {name: j6, lower: -360, upper: 360, home: 0, start: -90, end: 90}
tracked_point: [0.1, 0, 0]
urdf: urdf/mico.urdf
sources: |
  dh, joint_types: the paper's nominal table (../shared/data/faria2019/README.md), with
    s = sin30/sin60 evaluated (the expressions are kept in the comments above).
  home: initial positions of the data set README (0 90 90 0 0 0), which the nominal is
    compensated by.
  start, end: the paper's Table I gives the simulator's joint readings (initial 180 270
    270 180 180 180, start 90 180 90 90 90 90, end 270 for all), which are the nominal's
    joint values plus 180 deg on every joint: the initial row minus 180 is exactly the
    README's initial positions. They are stored here minus 180 deg, so that home, start,
    end and limits are all in the nominal's joint values. Checked against the recording
    MICO/jN.csv: start and end within 6 mm of the recorded ends, except joint 3, whose
    recording starts near -44 deg (reading 136), not at Table I's -90 (reading 90): the
    simulated arm did not reach it (probably the forearm meeting the upper arm).
  lower, upper: joints 1, 4, 5, 6 turn without limit on Kinova arms: one turn either
    way is given. Joints 2 and 3: the Kinova Jaco2 j2n6s300 URDF (../shared/urdf, MICO's
    family: 47..313 and 19..341 deg actuator readings), minus the same 180 deg; assumed,
    the MICO's own datasheet ranges were not at hand.
  tracked_point: in frame 6 of the nominal; estimated from the paper's recording
    ([0.1001, -0.0002, 0.0001] m), rounded to 1 mm.
  urdf: generated from the nominal by assets/robots/generate_urdfs.py (simple geometry).
