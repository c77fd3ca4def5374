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

"""The simulator node: executes joint_trajectory in closed loop and reports what it costs.

Subscribes ``joint_trajectory`` (reliable); publishes ``joint_states`` (position,
velocity, effort = the estimated motor torque) and ``end_effector_acceleration``
(``geometry_msgs/AccelStamped``, base frame, with the compliance mode) at
``joint_state_rate`` in simulated time, and per move a ``/diagnostics`` report (peak and
RMS torque per joint, peak tracking error, residual vibration along u and v over
``residual_window`` after the move, settle time, clipped torque steps).

Policies: a trajectory executes on receipt (header.stamp is not used); a new one during
a move replaces it at once, as ros2_control's joint_trajectory_controller does, if it
starts within ``start_tolerance`` of the simulated state. A trajectory with unknown or
missing joints, non-finite values, times that do not increase or a far start is
rejected with an ERROR report, and the simulation carries on unchanged. After a
(re)start the robot holds the home pose. ``real_time_factor`` 1.0 runs at wall-clock
speed, 0 as fast as possible.
"""

from __future__ import annotations

import gc
import sys
import traceback

from bspline_pnp.common.errors import BsplinePnpError
from bspline_pnp.ros import conversions
from bspline_pnp.ros.node_parameters import configure, run_node
from bspline_pnp.simulation.closed_loop import Session
from bspline_pnp.simulation.settings import build_config, load_values, NODE_NAME, PARAMETERS
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

#: Steps simulated per timer tick when running as fast as possible.
FAST_TICK_STEPS = 100
#: Period of the status report on /diagnostics [s].
STATUS_PERIOD = 1.0


class SimulatorNode(Node):
    """Thin ROS wrapper around ``simulation.Session``."""

    def __init__(self):
        """Read and check the configuration, then start holding the home pose.

        Raises:
            ConfigurationError: A bad simulator file, robot file or parameter value.
        """
        super().__init__(NODE_NAME)
        config, source = configure(self, PARAMETERS, load_values, build_config,
                                   'simulator.yaml')
        self._config = config
        self._session = Session(config.robot, config.simulation, config.home)
        self._start_ns = self.get_clock().now().nanoseconds
        # A deep history, so that a slow subscriber (a recorder) loses nothing for a second.
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self._states = self.create_publisher(JointState, 'joint_states', qos)
        self._acceleration = self.create_publisher(AccelStamped, 'end_effector_acceleration',
                                                   qos)
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', qos)
        self.create_subscription(JointTrajectory, 'joint_trajectory', self._on_trajectory, qos)
        dt = config.simulation.dt
        rate = config.values['joint_state_rate']
        self._steps = max(1, int(round(1.0 / (rate * dt))))
        factor = config.values['real_time_factor']
        period = self._steps * dt / factor if factor > 0.0 else 1e-4
        if factor == 0.0:
            self._steps = max(self._steps, FAST_TICK_STEPS)
        self.create_timer(period, self._on_tick)
        self._counts = {'moves': 0, 'rejected': 0}
        self.create_timer(STATUS_PERIOD, self._report_status)
        gc.freeze()  # as in the planner node: no full collector passes over the set-up
        home = ', '.join(f'{float(v):.4g}' for v in config.home)
        self.get_logger().info(
            f'simulating {config.robot.name} at {1 / dt:.0f} Hz, real-time factor '
            f'{factor:g}, holding [{home}] ({source})')

    def _stamp(self) -> int:
        return self._start_ns + int(round(self._session.time * 1e9))

    def _report_status(self) -> None:
        session = self._session
        activity = 'executing a move' if session.executing else 'holding'
        values = [('simulated_time', f'{session.time:.6g}'),
                  ('moves', str(self._counts['moves'])),
                  ('rejected', str(self._counts['rejected'])), ('activity', activity)]
        self._diagnostics.publish(conversions.status_report(
            self.get_fully_qualified_name(), DiagnosticStatus.OK, activity,
            self._config.robot.name, self._stamp(), values))

    def _on_trajectory(self, message: JointTrajectory) -> None:
        try:
            self._session.submit(conversions.reference_from_message(message))
        except BsplinePnpError as error:
            self._counts['rejected'] += 1
            self.get_logger().error(f'trajectory rejected: {error}')
            self._diagnostics.publish(conversions.rejection_report(
                error, self._config.robot.name, self._stamp(),
                self.get_fully_qualified_name()))
        except Exception as error:  # noqa: B902 - a callback must never raise
            self._counts['rejected'] += 1
            self.get_logger().error('internal error on a trajectory:\n'
                                    + traceback.format_exc())
            self._diagnostics.publish(conversions.rejection_report(
                error, self._config.robot.name, self._stamp(),
                self.get_fully_qualified_name()))

    def _on_tick(self) -> None:
        try:
            chunk = self._session.advance(self._steps)
        except Exception:  # noqa: B902 - a callback must never raise
            self.get_logger().error('simulation step failed:\n' + traceback.format_exc())
            return
        stamp = self._stamp()
        names = self._config.robot.joint_names
        self._states.publish(conversions.joint_state(
            names, stamp, chunk.position[-1], chunk.velocity[-1], chunk.torque[-1]))
        self._acceleration.publish(conversions.acceleration_message(
            self._config.robot.base_frame, stamp, chunk.end_effector[-1]))
        for summary in chunk.summaries:
            self._counts['moves'] += 1
            if summary['saturated_steps']:
                self.get_logger().warning(f'torque clipped in {summary["saturated_steps"]} '
                                          'steps of the last move')
            self._diagnostics.publish(conversions.move_report(
                summary, self._config.robot.name, stamp, self.get_fully_qualified_name()))


def main(args=None) -> int:
    """Run the simulator node until shutdown; exit status 1 on a configuration error."""
    return run_node(SimulatorNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
