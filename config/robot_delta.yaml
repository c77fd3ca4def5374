# The built-in default robot: a 4-axis Delta (three arms and a rotation axis).
#
# Sizes are loosely those of a 1 kg, ~1.1 m working-diameter industrial Delta of the
# ABB IRB 360-1/1130 class (public datasheet: 1130 mm working diameter, 1 kg payload;
# arm range -40 deg to +80 deg as commonly quoted for that robot). The link lengths,
# masses, inertias and motor limits are this project's estimates for such a robot, not
# manufacturer's figures: carbon-fibre arms with aluminium hubs, a 12:1 gearbox, and
# motors of about 100 N m peak at the arm. The paper's EAC path (0.7 m wide, 0.025 m
# high) fits inside the workspace at z = -0.8 m with an arm angle margin of 14 deg.
format: bspline_pnp.robot/1
name: delta_default
type: delta
base_frame: base_link
tip_frame: tool0
rotation_axis: true
# Smallest singularity measure accepted anywhere on a path (1 = far from singular).
singularity_threshold: 0.1
geometry:
  base_radius: 0.20       # [m] motor axes from the centre
  platform_radius: 0.05   # [m] forearm joints from the platform centre
  upper_arm: 0.35         # [m] motor axis to elbow
  forearm: 0.80           # [m] parallelogram length
  tool_offset: 0.0        # [m] tool point below the platform centre
inertia:
  upper_arm_mass: 1.0     # [kg] one proximal arm
  upper_arm_com: 0.15     # [m] its centre of mass from the motor axis
  motor_inertia: 0.02     # [kg m^2] rotor and gearbox reflected to the arm (1.4e-4 x 12^2)
  forearm_mass: 0.25      # [kg] one forearm pair with its ball joints
  elbow_fraction: 0.5     # share of the forearm mass lumped at the elbow
  platform_mass: 0.4      # [kg] platform with tool flange
  payload_mass: 0.5       # [kg] gripper and part
  tool_inertia: 0.001     # [kg m^2] rotating tool and payload about z, with the z-axis drive
joints:
  - {name: arm_1, position: [-0.7, 1.4], velocity: 20.0, acceleration: 600.0, jerk: null,
     torque: 100.0}
  - {name: arm_2, position: [-0.7, 1.4], velocity: 20.0, acceleration: 600.0, jerk: null,
     torque: 100.0}
  - {name: arm_3, position: [-0.7, 1.4], velocity: 20.0, acceleration: 600.0, jerk: null,
     torque: 100.0}
  - {name: tool_rotation, position: [-6.3, 6.3], velocity: 30.0, acceleration: 600.0,
     jerk: null, torque: 3.0}
# The paper's EAC (b = 0.7 m, h = 0.025 m) placed in this robot's workspace.
reference_move:
  start: [-0.35, 0.0, -0.8, 0.0]
  goal: [0.35, 0.0, -0.8, 0.0]
  height: 0.025
# The end effector's lightly damped modes, one per axis: horizontal (along the move) and
# vertical. Assumed values of the order reported for lightweight parallel pick-and-place
# robots (lowest modes in the tens of Hz), not measurements: identify yours from an
# accelerometer recording and write them here. Shaped plans (`shaping`) and the
# simulator's plant (unless its file sets other modes) use them.
modes:
  - {axis: horizontal, frequency: 20.0, damping: 0.03}
  - {axis: vertical, frequency: 30.0, damping: 0.03}
