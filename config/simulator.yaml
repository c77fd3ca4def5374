# Parameters of the simulator node and of `bspline-pnp simulate` (ROS 2 parameter-file
# layout). Gains are for the default Delta: with its reduced arm inertia of about
# 0.25 kg m^2, kp = 3000 N m/rad and kd = 40 N m s/rad give a joint loop of about 17 Hz
# with a damping ratio near 0.8; the tool axis (0.001 kg m^2) gets the same bandwidth.
#
# The plant's end-effector modes default to the robot file's `modes` (frequency_* = 0);
# set frequency_* (and damping_*) here to run a plan made with the robot file's (believed)
# modes on a plant whose modes differ. The built-in modes are assumptions, not
# measurements: the lowest natural frequencies of lightweight parallel pick-and-place
# robots are reported in the tens of Hz (e.g. Hoevenaars, Krut & Herder, Mech. Mach.
# Theory 148 (2020) 103775, model and measure them for the Heli4 robot), and carbon-fibre
# structures have damping ratios of a few per cent. `bspline-pnp vibration` shows how the
# results depend on them.
simulator_node:
  ros__parameters:
    robot: delta
    dt: 0.001                    # [s] 1 kHz control step: trajectory, joint_states, accelerometer
    servo_period: 0.00025        # [s] 4 kHz drive servo loop and RK4 step (dt: loop at 1 kHz)
    kp: [3000.0, 3000.0, 3000.0, 2.0]
    kd: [40.0, 40.0, 40.0, 0.06]
    feed_forward: trajectory     # trajectory | inverse_dynamics | none
    backend: compiled            # compiled | pinocchio
    frequency_u: 0.0             # [Hz] 0: the robot file's horizontal mode
    frequency_v: 0.0             # [Hz] 0: the robot file's vertical mode
    damping_u: 0.03              # used with frequency_u > 0
    damping_v: 0.03              # used with frequency_v > 0
    residual_window: 2.0         # [s]
    settle_threshold: 0.5        # [m/s^2]
    start_tolerance: 0.01        # [rad]
    max_duration: 60.0           # [s] longer trajectories are refused
    max_points: 100000           # trajectories with more points are refused
    real_time_factor: 1.0        # 0: as fast as possible
    joint_state_rate: 100.0      # [Hz]
    home: []                     # empty: the robot's home pose
