# Rethink Robotics Sawyer as the paper used it (a real robot). Schema: identify/io/robots.py.
name: sawyer
description: Rethink Robotics Sawyer, 7R arm with shoulder, elbow and wrist offsets, the paper's real Sawyer
units: {length: m, angle: deg}
joint_types: RRRRRRR
dh:  # [a, alpha, d, theta]
  - [0.081, -90, 0.317, 0]
  - [0, 90, 0.1925, 90]
  - [0, -90, 0.400, 0]
  - [0, 90, -0.1685, 0]
  - [0, -90, 0.400, 0]
  - [0, 90, 0.1363, 0]
  - [0, 0, 0.13375, 0]
joints:  # names j1..j7 are Sawyer's right_j0..right_j6; home, start, end = Table I
  - {name: j1, lower: -174.769316, upper: 174.769316, home: 90, start: -35, end: 105}
  - {name: j2, lower: -218.772475, upper: 130.771887, home: -90, start: -105, end: 35}
  - {name: j3, lower: -174.832342, upper: 174.832342, home: 0, start: -70, end: 70}
  - {name: j4, lower: -174.832342, upper: 174.832342, home: -90, start: -110, end: 30}
  - {name: j5, lower: -170.982065, upper: 170.982065, home: 0, start: -70, end: 70}
  - {name: j6, lower: -170.982065, upper: 170.982065, home: 90, start: -35, end: 105}
  - {name: j7, lower: -269.886040, upper: 269.886040, home: 0, start: -70, end: 70}
tracked_point: [-0.017364817766693033, -0.0984807753012208, 0]
urdf: urdf/sawyer.urdf
sources: |
  dh, joint_types: the paper's nominal table (../shared/data/faria2019/README.md). The
    Sawyer URDF of ../shared/urdf gives the same table except d7 (0.110: it ends at
    right_l6, 23.75 mm before the hand frame) and theta6 (+0.0004 deg, its rounded pi),
    so its joint values are the table's.
  home: initial positions of the data set README (90 -90 0 -90 0 90 0).
  start, end: the paper's Table I; checked against the recording SAWYER1/jN.csv (within
    2.8 mm of the recorded ends).
  lower, upper: the Sawyer URDF of ../shared/urdf (robosuite's sawyer_description),
    converted from radians (3.0503, -3.8183..2.2824, 3.0514, 3.0514, 2.9842, 2.9842, 4.7104).
  tracked_point: in frame 7 of the nominal: 0.1 m from the last axis, 10 deg from -y7,
    i.e. 0.1 (-sin 10, -cos 10, 0); the paper's recording gives [-0.0172, -0.0985,
    -0.0010] m (Sawyer's hand frame is turned 10 deg about the last axis).
  urdf: generated from the nominal by assets/robots/generate_urdfs.py (the ../shared
    Sawyer URDF has no meshes).
