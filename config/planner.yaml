# Parameters of the planner node (ROS 2 parameter-file layout; `ros2 param describe
# /planner_node <name>` gives each one's unit, range and meaning). Floats are written with
# a decimal point so that the file also works with --params-file on a full ROS install.
planner_node:
  ros__parameters:
    robot: delta                 # 'delta', 'scara' or a robot YAML file
    policy: both                 # paper | joint | both
    torque_headroom: 0.1         # plan within 90 % of each torque limit (feedback margin)
    shaping: none                # none | zv | zvd | ei: shape for the robot file's modes
    base_frame: ''               # empty: the robot's base frame (base_link)
    v_max: 10.0                  # [m/s]    the paper's EAC limits
    a_max: 160.0                 # [m/s^2]
    j_max: 0.0                   # [m/s^3]  0: no Cartesian jerk limit
    yaw_rate_max: 0.0            # [rad/s]  0: none
    yaw_acc_max: 0.0             # [rad/s^2] 0: none
    height: 0.025                # [m] clearance of P3 above the higher end
    eta: 0.5
    table: default               # lambda 0-1000 (vertical to 2 m at 2 mm); paper: Table 2, 5-42
    out_of_domain: error         # error | optimize
    w_a: 0.0                     # 0: the table's weight
    period: 0.001                # [s] 1 kHz
    stamp_policy: zero           # zero: start on receipt | now: plan time + start_delay
    start_delay: 0.0             # [s]
    durability: volatile         # volatile | transient_local (needs stamp_policy: now)
    queue_depth: 10              # topics (transient_local keeps the last 1)
    service_queue_depth: 0       # requests queued while busy: 0 all; N the last N (older lost)
    wait_for_subscribers: 0      # serve only once joint_trajectory has this many subscribers
    subscriber_timeout: 10.0     # [s] then serve anyway, status ERROR
    effort: none                 # none: points without effort (position/velocity JTC) |
                                 # feed_forward: with the feed-forward torque (effort JTC)
    point_tolerance: 0.0         # [rad] >0: fewer points, the controller's quintic within it
    state_tolerance: 0.01        # [rad] start must be this close to joint_states; 0: off
    path_tolerance: [0.1]        # [rad] a joint further from the path: the move is aborted
    goal_tolerance: [0.01]       # [rad] within it, at rest, by T + goal_time: executed
    goal_time: 0.5               # [s]
    dwell: 0.0                   # [s] a request during a move of ours: its goal, then this
    state_timeout: 0.5           # [s] an older joint state is not planned from; 0: any age
    still_velocity: 0.02         # [rad/s] a faster robot no plan of ours explains: refused
    state_wait: 2.0              # [s] serve once a joint state arrived, or after this long
    status_period: 1.0           # [s] status report on /diagnostics
    quaternion_tolerance: 0.01
