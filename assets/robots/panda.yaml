# Franka Emika Panda, in Franka's own modified (Craig) DH. Schema: identify/io/robots.py.
name: panda
description: Franka Emika Panda, 7R redundant collaborative arm, Franka's published modified DH
units: {length: m, angle: deg}
joint_types: RRRRRRR
convention: modified
dh:  # modified DH [a_{i-1}, alpha_{i-1}, d_i, theta_i]; row 8 is Franka's fixed flange row
  - [0, 0, 0.333, 0]
  - [0, -90, 0, 0]
  - [0, 90, 0.316, 0]
  - [0.0825, 90, 0, 0]
  - [-0.0825, -90, 0.384, 0]
  - [0, 90, 0, 0]
  - [0.088, 90, 0, 0]
  - [0, 0, 0.107, 0]
joints:  # names as in the URDF; home = Franka's "ready" pose; start/end: the default sweep
  - {name: panda_joint1, lower: -166.0031, upper: 166.0031, home: 0}
  - {name: panda_joint2, lower: -101.0010, upper: 101.0010, home: -45}
  - {name: panda_joint3, lower: -166.0031, upper: 166.0031, home: 0}
  - {name: panda_joint4, lower: -176.0012, upper: -3.9992, home: -135}
  - {name: panda_joint5, lower: -166.0031, upper: 166.0031, home: 0}
  - {name: panda_joint6, lower: -1.0027, upper: 215.0024, home: 90}
  - {name: panda_joint7, lower: -166.0031, upper: 166.0031, home: 45}
urdf: urdf/panda/panda.urdf
sources: |
  dh: Franka's documentation, "Robot and interface specifications", section
    "Denavit-Hartenberg parameters" (https://frankaemika.github.io/docs/control_parameters.html),
    which writes the Panda in Craig's modified convention, one row per joint with
    a (m), d (m), alpha (rad), theta (rad): joint 1 a 0, d 0.333, alpha 0; joint 2 a 0,
    d 0, alpha -pi/2; joint 3 a 0, d 0.316, alpha pi/2; joint 4 a 0.0825, d 0, alpha
    pi/2; joint 5 a -0.0825, d 0.384, alpha -pi/2; joint 6 a 0, d 0, alpha pi/2;
    joint 7 a 0.088, d 0, alpha pi/2; flange a 0, d 0.107, alpha 0, theta 0 (every
    theta is the joint variable, offset 0). The same numbers are the joint origins of
    the URDF below (tests/test_forms.py identifies its exact axes and gets this table).
  lower, upper: the same page's joint position limits, q_max = 2.8973 1.7628 2.8973
    -0.0698 2.8973 3.7525 2.8973 rad, q_min = -2.8973 -1.7628 -2.8973 -3.0718 -2.8973
    -0.0175 -2.8973 rad (written here in degrees, 4 decimals).
  home: the "ready" pose of Franka's examples and franka_ros (0, -pi/4, 0, -3pi/4, 0,
    pi/2, pi/4): inside every limit, away from singularities (joint 4 must stay
    negative, joint 6 positive).
  start, end: none published (the paper recorded no Panda): the robot-file default, a
    third of each joint's range around home, clipped to the limits (identify/io/robots.py;
    the paper found a third of the range enough).
  tracked_point: none given: simulations track the default point 0.1 m off the last
    axis in the flange frame (identify/simulate/recordings.py).
  urdf: Franka's franka_description Panda as redistributed by example-robot-data 6.0.0,
    unchanged (Apache-2.0, urdf/panda/LICENSE); its end link panda_hand_tcp is 0.1034 m
    beyond the flange.
