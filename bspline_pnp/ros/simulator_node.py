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

Policies: a trajectory executes on receipt (header.stamp is not used), its times counted
from its arrival; a new one during a move replaces it at once, as ros2_control's
joint_trajectory_controller does. It must start within ``start_tolerance`` of the
simulated state, or, if its first point has a time_from_start > 0, the drive goes there
from its state by a quintic, as the controller interpolates from its state before a first
point: a trajectory that holds the rest of the executing one continues it seamlessly.
While a trajectory is taken in, the simulation waits at the instant it arrived (at most
``CATCH_UP``) and catches up once it has started. A trajectory with unknown or missing
joints, arrays of the wrong length, non-finite values, times that do not
increase, more than ``max_points`` points or longer than ``max_duration``, a point
outside the robot's position or velocity limits, or a far start is rejected with an
ERROR report naming the worst value, and the simulation carries on unchanged. Should the
integration ever fail (non-finite values, the robot leaving the model's workspace), the
move is stopped, the robot holds its last finite state at rest, and an ERROR report
says so: ``joint_states`` is always finite. After a (re)start the robot holds the home
pose. ``real_time_factor`` 1.0 runs at wall-clock speed, 0 as fast as possible.
Parameters set at runtime apply at once (checked as a whole; the move under way keeps its
feed-forward), except the read-only ones, which are refused.

A trajectory is taken in (deserialized, checked, sampled for execution) on a thread of its
own, in order of arrival, and started by the control loop at its next tick: a large one
(up to ``max_points``, ``max_duration``) never stops ``joint_states``. At most
``TAKE_IN_QUEUE`` wait to be taken in; one more is refused.
"""

from __future__ import annotations

import collections
import gc
import queue
import sys
import threading
import time
import traceback

from bspline_pnp.common.errors import BsplinePnpError
from bspline_pnp.ros import conversions
from bspline_pnp.ros.node_parameters import apply_or_refuse, configure, run_node, \
    updated_values
from bspline_pnp.simulation.closed_loop import Session, TrajectoryRejected
from bspline_pnp.simulation.settings import build_config, load_values, NODE_NAME, PARAMETERS, \
    SPECS
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

#: Steps simulated per timer tick when running as fast as possible.
FAST_TICK_STEPS = 100
#: Period of the status report on /diagnostics [s].
STATUS_PERIOD = 1.0
#: Longest simulated time a late tick catches up [s].
CATCH_UP = 0.25
#: Trajectories that may wait to be taken in (the subscription's history depth); one more
#: is refused.
TAKE_IN_QUEUE = 200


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
        self._incoming = queue.Queue(TAKE_IN_QUEUE)  # raw trajectories, in order of arrival
        self._taken = collections.deque()  # prepared moves or the errors that refused them
        # (simulated, wall-clock) arrival times of the trajectories not started yet
        self._arrivals = collections.deque()
        self._worker = threading.Thread(target=self._take_in, name='trajectory take-in',
                                        daemon=True)
        self._worker.start()
        self.create_subscription(JointTrajectory, 'joint_trajectory', self._on_trajectory, qos,
                                 raw=True)
        self._tick = None
        self._start_ticking()
        self._counts = {'moves': 0, 'rejected': 0, 'faults': 0}
        self._last_fault = ''
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(STATUS_PERIOD, self._report_status)
        gc.freeze()  # as in the planner node: no full collector passes over the set-up
        home = ', '.join(f'{float(v):.4g}' for v in config.home)
        self.get_logger().info(
            f'simulating {config.robot.name} at {1 / config.simulation.dt:.0f} Hz (drive loop '
            f'{1 / config.simulation.servo_period:.0f} Hz), real-time '
            f"factor {config.values['real_time_factor']:g}, holding [{home}] ({source})")

    def _start_ticking(self) -> None:
        """(Re)create the stepping timer for the current real-time factor."""
        config = self._config
        dt = config.simulation.dt
        steps = max(1, int(round(1.0 / (config.values['joint_state_rate'] * dt))))
        factor = config.values['real_time_factor']
        period = steps * dt / factor if factor > 0.0 else 1e-4
        self._steps = max(steps, FAST_TICK_STEPS) if factor == 0.0 else steps
        # simulated time follows the wall clock from here: a late tick catches up
        self._origin = (time.monotonic(), self._session.time)
        if self._tick is not None:
            self.destroy_timer(self._tick)
        self._tick = self.create_timer(period, self._on_tick)

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Apply a change at once (checked as a whole), or refuse it with the reason."""
        values = updated_values(self._config.values, parameters, SPECS)

        def apply():
            config = build_config(values, '<set_parameters>', self._config.robot)
            self._session.update(config.simulation)
            rate_changed = (config.values['real_time_factor']
                            != self._config.values['real_time_factor'])
            self._config = config
            if rate_changed:
                self._start_ticking()
        return apply_or_refuse(apply)

    def _stamp(self) -> int:
        return self._start_ns + int(round(self._session.time * 1e9))

    def _report_status(self) -> None:
        session = self._session
        activity = 'executing a move' if session.executing else 'holding'
        values = [('simulated_time', f'{session.time:.6g}'),
                  ('moves', str(self._counts['moves'])),
                  ('rejected', str(self._counts['rejected'])),
                  ('faults', str(self._counts['faults'])), ('activity', activity)]
        level, message = DiagnosticStatus.OK, activity
        if self._counts['faults']:
            level = DiagnosticStatus.WARN
            message += f'; last integration fault: {self._last_fault}'
        self._diagnostics.publish(conversions.status_report(
            self.get_fully_qualified_name(), level, message, self._config.robot.name,
            self._stamp(), values))

    def _simulated_now(self):
        """Return the simulated time the wall clock is at now, on the step grid [s].

        None when the simulation runs as fast as it can: a trajectory then starts when it
        has been taken in.
        """
        factor = self._config.values['real_time_factor']
        if factor == 0.0:
            return None
        wall, simulated = self._origin
        dt = self._config.simulation.dt
        now = (time.monotonic() - wall) * factor + simulated
        return max(round(now / dt) * dt, self._session.time)

    def _on_trajectory(self, data: bytes) -> None:
        arrival = self._simulated_now()
        try:  # timed from its arrival, as a controller times it from its receipt
            self._incoming.put_nowait((data, arrival))
            self._arrivals.append((arrival, time.monotonic()))
        except queue.Full:
            self._reject(TrajectoryRejected(
                'trajectories waiting to be taken in', TAKE_IN_QUEUE + 1,
                f'[0, {TAKE_IN_QUEUE}]', 'this one is refused'))

    def _take_in(self) -> None:
        """Deserialize, check and sample each trajectory, away from the control loop."""
        while True:
            item = self._incoming.get()
            if item is None:
                return
            data, arrival = item
            try:
                message = deserialize_message(data, JointTrajectory)
                self._taken.append(self._session.prepare(
                    conversions.reference_from_message(message), arrival))
            except Exception as error:  # noqa: B902 - every refusal is reported by the loop
                self._taken.append(error)

    def _start_taken(self) -> None:
        """Start (or report the refusal of) what was taken in since the last tick."""
        while self._taken:
            item = self._taken.popleft()
            self._arrivals.popleft()
            try:
                if isinstance(item, Exception):
                    raise item
                self._session.start(item)
            except Exception as error:  # noqa: B902 - a callback must never raise
                self._reject(error)

    def _reject(self, error: Exception) -> None:
        self._counts['rejected'] += 1
        if isinstance(error, BsplinePnpError):
            self.get_logger().error(f'trajectory rejected: {error}')
        else:
            self.get_logger().error('internal error on a trajectory:\n' + ''.join(
                traceback.format_exception(error)))
        self._diagnostics.publish(conversions.rejection_report(
            error, self._config.robot.name, self._stamp(), self.get_fully_qualified_name()))

    def destroy_node(self) -> None:
        """Stop the take-in thread, then leave the graph."""
        try:
            self._incoming.put_nowait(None)
        except queue.Full:  # a daemon thread: it ends with the process
            pass
        else:
            self._worker.join(timeout=1.0)
        super().destroy_node()

    def _steps_due(self) -> int:
        """Count the steps that bring simulated time to the wall clock's (times the factor).

        A tick that comes late (a busy machine) simulates the steps it missed, up to
        ``CATCH_UP`` seconds; beyond, the simulation lags for good and the origin moves.
        """
        factor = self._config.values['real_time_factor']
        if factor == 0.0:
            return self._steps
        dt = self._config.simulation.dt
        wall, simulated = self._origin
        due = int(round(((time.monotonic() - wall) * factor + simulated - self._session.time)
                        / dt))
        most = max(self._steps, int(CATCH_UP / dt))
        if due > most:
            self._origin = (time.monotonic(), self._session.time + most * dt)
            return most
        return due

    def _on_tick(self) -> None:
        self._start_taken()
        steps = self._steps_due()
        if self._arrivals and self._arrivals[0][0] is not None:
            # A trajectory arrived and is being taken in: simulate up to its arrival only,
            # so that it starts there (and catch up then), unless it takes too long.
            arrival, wall = self._arrivals[0]
            if time.monotonic() - wall <= CATCH_UP:
                dt = self._config.simulation.dt
                steps = min(steps, int(round((arrival - self._session.time) / dt)))
        if steps <= 0:
            return
        try:
            chunk = self._session.advance(steps)
        except Exception:  # noqa: B902 - a callback must never raise
            self.get_logger().error('simulation step failed:\n' + traceback.format_exc())
            return
        stamp = self._stamp()
        for fault in chunk.faults:
            self._counts['faults'] += 1
            self._last_fault = fault
            self.get_logger().error(f'simulation fault: {fault}')
            self._diagnostics.publish(conversions.rejection_report(
                RuntimeError(fault), self._config.robot.name, stamp,
                self.get_fully_qualified_name(), 'simulation fault'))
        names = self._config.robot.joint_names
        # One state per joint_state period, those a late tick caught up included (as fast
        # as possible: the last only).
        every = self._steps if self._config.values['real_time_factor'] > 0.0 else len(chunk.t)
        for k in range((len(chunk.t) - 1) % every, len(chunk.t), every):
            at = stamp - int(round((chunk.t[-1] - chunk.t[k]) * 1e9))
            self._states.publish(conversions.joint_state(
                names, at, chunk.position[k], chunk.velocity[k], chunk.torque[k]))
            self._acceleration.publish(conversions.acceleration_message(
                self._config.robot.base_frame, at, chunk.end_effector[k]))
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
