# Universal Robots UR3 (CB3) as the paper used it (simulated in V-REP). Schema: identify/io/robots.py.
name: ur3
description: Universal Robots UR3 (CB3), 6R collaborative arm (500 mm reach), the paper's simulated UR3
units: {length: m, angle: deg}
joint_types: RRRRRR
dh:  # [a, alpha, d, theta], standard DH
  - [0, -90, 0.1519, 0]
  - [0.24365, 0, 0, 0]
  - [0.21325, 0, 0, 0]
  - [0, -90, 0.11235, 0]
  - [0, 90, 0.08535, 0]
  - [0, 0, 0.0819, 0]
joints:  # names as in the URDF; home, start, end = the paper's Table I
  - {name: shoulder_pan_joint, lower: -360, upper: 360, home: 0, start: -90, end: 90}
  - {name: shoulder_lift_joint, lower: -360, upper: 360, home: 0, start: -115, end: 0}
  - {name: elbow_joint, lower: -360, upper: 360, home: -90, start: -145, end: 0}
  - {name: wrist_1_joint, lower: -360, upper: 360, home: 0, start: -90, end: 90}
  - {name: wrist_2_joint, lower: -360, upper: 360, home: 90, start: -90, end: 90}
  - {name: wrist_3_joint, lower: -360, upper: 360, home: 0, start: -90, end: 90}
tracked_point: [0, 0.1, 0]
urdf: urdf/ur3/urdf/ur3_robot.urdf
sources: |
  dh, joint_types: the paper's nominal table (../shared/data/faria2019/README.md). It is
    UR's published DH seen from the ROS base_link (turned 180 deg about z): the real
    URDF below gives exactly this table (tests/test_urdf.py), so its joint values are
    the table's.
  home: initial positions of the data set README (0 0 -90 0 90 0).
  start, end: the paper's Table I; checked against the recording UR3/jN.csv (nominal
    forward kinematics at start/end within 7.2 mm of the first/last recorded points).
  lower, upper: UR3 CB3 technical specifications, +-360 deg on all joints (wrist 3 is
    unlimited there). The ROS URDF limits the elbow to +-180 deg.
  tracked_point: in frame 6 of the nominal; estimated from the paper's recording
    ([-0.0001, 0.1004, -0.0009] m), rounded to 1 mm.
  urdf: the ROS-Industrial ur_description UR3 (via example-robot-data 6.0.0), BSD-3-Clause,
    licence in urdf/ur3/LICENSE; mesh paths made relative, collision meshes (not shipped)
    removed.
