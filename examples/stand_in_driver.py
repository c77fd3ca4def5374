# Copyright 2026 The bspline_pnp Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""A stand-in robot driver: what the planner needs from yours, in about 100 lines.

It does what a ros2_control cell with a joint_trajectory_controller does at its
interfaces: publishes ``joint_states`` (position and velocity of every joint, at
``--rate`` Hz) and executes each ``joint_trajectory`` from its header.stamp (zero: from
its receipt), replacing the one under way, by interpolating its points in time (here
linearly, from its state before a first point after time 0: a real controller uses
splines). ``--time-constant TAU`` makes it follow sluggishly (a
first-order lag of TAU seconds behind the trajectory), as a drive that cannot keep up.

    python examples/stand_in_driver.py --robot delta [--rate 100] [--time-constant 0.0]
"""

import argparse
import sys

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory


class StandInDriver(Node):
    """Publishes joint_states and executes joint_trajectory, kinematically."""

    def __init__(self, names, home, rate, time_constant):
        """Hold ``home`` and start publishing."""
        super().__init__('stand_in_driver')
        self.names, self.period = list(names), 1.0 / rate
        # the share of the gap to the target closed in one period (1: at once)
        self.gain = min(1.0, self.period / time_constant) if time_constant > 0.0 else 1.0
        self.position = np.array(home, dtype=float)
        self.velocity = np.zeros_like(self.position)
        self.move = None  # (start [ns], times, positions) of the trajectory under way
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.states = self.create_publisher(JointState, 'joint_states', qos)
        self.create_subscription(JointTrajectory, 'joint_trajectory', self.on_trajectory, qos)
        self.create_timer(1.0 / rate, self.on_tick)

    def on_trajectory(self, message):
        """Take a trajectory on receipt, as the joint_trajectory_controller does."""
        if list(message.joint_names) != self.names or not message.points:
            self.get_logger().error(f'refused a trajectory for {list(message.joint_names)}')
            return
        times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                          for p in message.points])
        positions = np.array([p.positions for p in message.points])
        if times[0] > 0.0:  # from where it is to the first point
            times, positions = np.append(0.0, times), np.vstack([self.position, positions])
        stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        self.move = (stamp or self.get_clock().now().nanoseconds, times, positions)

    def on_tick(self):
        """Advance the trajectory under way and publish the state."""
        if self.move is not None:
            began, times, positions = self.move
            t = (self.get_clock().now().nanoseconds - began) * 1e-9
            target = np.array([np.interp(t, times, positions[:, j])
                               for j in range(len(self.names))])
            new = self.position + self.gain * (target - self.position)
            self.velocity = (new - self.position) / self.period
            self.position = new
            if t > times[-1] and np.max(np.abs(target - new)) < 1e-9:
                self.move, self.velocity = None, np.zeros_like(self.position)
        message = JointState(name=self.names, position=self.position.tolist(),
                             velocity=self.velocity.tolist())
        message.header.stamp = self.get_clock().now().to_msg()
        self.states.publish(message)


def main(argv=None):
    """Run the stand-in driver until SIGINT."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--robot', default='delta', help="'delta', 'scara' or a robot file")
    parser.add_argument('--rate', type=float, default=100.0, help='joint_states rate [Hz]')
    parser.add_argument('--time-constant', type=float, default=0.0,
                        help='follow with a first-order lag of this time constant [s]')
    args, ros_args = parser.parse_known_args(argv)
    from bspline_pnp.robots.config import load_robot
    robot = load_robot(args.robot)
    rclpy.init(args=ros_args)
    node = StandInDriver(robot.joint_names, robot.home, args.rate, args.time_constant)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
