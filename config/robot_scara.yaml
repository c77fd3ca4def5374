# The second built-in robot: a 4-DOF SCARA (R-R-P-R) from urdf/scara.urdf.
#
# A 600 mm reach class arm (two 0.30 m links, 0.20 m quill stroke). Speed limits are of
# the order found in public datasheets for SCARAs of this size (about 400 deg/s and
# 650 deg/s on the first two axes, 1.1 m/s on the quill, 1900 deg/s on the tool); the
# acceleration and torque limits are this project's estimates.
format: bspline_pnp.robot/1
name: scara_default
type: serial
urdf: scara.urdf          # next to this file, or in the package's urdf folder
base_frame: base_link
tip_frame: tool0
task: position_yaw        # x, y, z and the yaw of the tool about the base z axis
singularity_threshold: 0.01
home: [1.0, 1.5, 0.1, 0.0]   # elbow-left seed of the path IK [rad, rad, m, rad]
ik: {tolerance: 1.0e-11, max_iterations: 100, damping: 1.0e-10}
joints:
  - {name: joint_1, position: [-2.6, 2.6], velocity: 7.0, acceleration: 60.0, jerk: null,
     torque: 60.0}
  - {name: joint_2, position: [-2.5, 2.5], velocity: 11.0, acceleration: 120.0, jerk: null,
     torque: 30.0}
  - {name: joint_3, position: [0.0, 0.2], velocity: 1.1, acceleration: 20.0, jerk: null,
     torque: 150.0}
  - {name: joint_4, position: [-6.28, 6.28], velocity: 30.0, acceleration: 600.0,
     jerk: null, torque: 5.0}
reference_move:
  start: [-0.35, 0.3, 0.05, 0.0]
  goal: [0.35, 0.3, 0.05, 0.0]
  height: 0.025
# Lightly damped modes of the tool, one per axis (assumed, not measured; see
# robot_delta.yaml).
modes:
  - {axis: horizontal, frequency: 12.0, damping: 0.03}
  - {axis: vertical, frequency: 25.0, damping: 0.03}
