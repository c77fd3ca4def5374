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

Policies: as ros2_control's joint_trajectory_controller does, a trajectory's time 0 is its
header.stamp, or its receipt if the stamp is 0 (with ``real_time_factor`` 0, when it has
been taken in); a new one during a move replaces the one under way. It must start within
``start_tolerance`` of the simulated state, or, if its first point has a time_from_start >
0, the drive goes there from its state by a quintic, as the controller interpolates from
its state before a first point: a trajectory that holds the rest of the executing one
continues it seamlessly. While a trajectory that arrived at a robot at rest is taken in,
the simulation waits at the instant it arrived (at most ``HOLD``; one to start on receipt
that took longer starts at its beginning) and catches up once it has started; joint_states
are stamped on the ROS clock. A stall is caught up by the tick after the first late one,
so that a trajectory received meanwhile still starts at its receipt (one that starts more
than ``LATE_START`` after it is named in a WARN); a stall beyond ``CATCH_UP`` is skipped,
not caught up: a WARN in the log and in the status, whose ``time_skipped`` adds it up. A
trajectory with unknown or missing joints, arrays of the wrong length, non-finite values,
times that do not increase, more than ``max_points`` points or longer than
``max_duration``, a point outside the robot's position or velocity limits, or a far start
is rejected with an ERROR report naming the worst value, and the simulation carries on
unchanged. Should the integration ever fail (non-finite values, the robot leaving the
model's workspace), the move is stopped, the robot holds its last finite state at rest, and
an ERROR report says so: ``joint_states`` is always finite. After a (re)start the robot
holds the home pose. ``real_time_factor`` 1.0 runs at wall-clock speed, 0 as fast as
possible. Parameters set at runtime apply at once (checked as a whole; the move under way
keeps its feed-forward), except the read-only ones, which are refused.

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
from bspline_pnp.robots import kernels
from bspline_pnp.ros import conversions
from bspline_pnp.ros.node_parameters import apply_or_refuse, configure, run_node, \
    updated_values
from bspline_pnp.simulation.closed_loop import Chunk, Session, TrajectoryRejected
from bspline_pnp.simulation.settings import build_config, load_values, NODE_NAME, PARAMETERS, \
    SPECS
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

#: Steps simulated per timer tick when running as fast as possible.
FAST_TICK_STEPS = 100
#: Period of the status report on /diagnostics [s].
STATUS_PERIOD = 1.0
#: Longest simulated time a late tick catches up [s]. A robot's time goes on while the
#: simulator's process waits for the CPU. With 0.25 s, two cells beside another test run
#: on 2 cores had a move arrive 11 ms late and the next one abort on the path tolerance
#: with the error of a constant lag of about that much (a stall just over 0.25 s lost, as
#: inferred; not measured). A stall longer than this (a stopped process) is lost.
CATCH_UP = 2.0
#: A trajectory for a robot at rest that starts later than this after its receipt is
#: named in a WARN (its sender's schedule is off by as much) [s].
LATE_START = 0.01
#: Longest a robot at rest waits at the arrival of a trajectory being taken in [s]: a move's
#: take-in is done well before; a larger one starts later, and joint_states go on.
HOLD = 0.1
#: What the take-in gives for a trajectory that a newer one superseded on arrival.
SUPERSEDED = 'superseded on arrival'
#: How often the interpreter lets another thread run [s] (Python's default: 5 ms, which
#: would hold the control loop up that long while the take-in thread works).
SWITCH_INTERVAL = 0.0005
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
        # the control loop gets the interpreter back soon while the take-in thread works
        sys.setswitchinterval(SWITCH_INTERVAL)
        config, source = configure(self, PARAMETERS, load_values, build_config,
                                   'simulator.yaml')
        self._config = config
        # its dynamics kernels loaded (or compiled) before the clock starts
        self.get_logger().info(kernels.loading(config.robot))
        seconds = kernels.warm_up(config.robot)
        self.get_logger().info(f'planning kernels ready in {seconds:.1f} s')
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
        self._counts = {'moves': 0, 'rejected': 0, 'faults': 0, 'superseded': 0}
        self._lost = 0.0  # simulated time skipped after stalls beyond CATCH_UP [s]
        self._deferred = False  # whether the last tick was late and left its catch-up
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
        self._set_origin(self._session.time)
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

    def _set_origin(self, simulated: float) -> None:
        """Tie simulated time to the wall and ROS clocks from now on (a stall is lost)."""
        self._origin = (time.monotonic(), simulated, self.get_clock().now().nanoseconds)

    def _stamp(self, simulated=None) -> int:
        """Return the ROS time [ns] of a simulated time (default: now's), as stamped."""
        simulated = self._session.time if simulated is None else simulated
        factor = self._config.values['real_time_factor']
        if factor == 0.0:
            return self._start_ns + int(round(simulated * 1e9))
        _, origin, ros = self._origin
        return ros + int(round((simulated - origin) / factor * 1e9))

    def _report_status(self) -> None:
        session = self._session
        activity = 'executing a move' if session.executing else 'holding'
        values = [('simulated_time', f'{session.time:.6g}'),
                  ('moves', str(self._counts['moves'])),
                  ('rejected', str(self._counts['rejected'])),
                  ('superseded_on_arrival', str(self._counts['superseded'])),
                  ('faults', str(self._counts['faults'])),
                  ('time_skipped', f'{self._lost:.6g}'), ('activity', activity)]
        level, message = DiagnosticStatus.OK, activity
        if self._counts['faults']:
            level = DiagnosticStatus.WARN
            message += f'; last integration fault: {self._last_fault}'
        if self._lost:
            level = DiagnosticStatus.WARN
            message += f'; {self._lost:.3f} s of simulated time skipped after stalls'
        self._diagnostics.publish(conversions.status_report(
            self.get_fully_qualified_name(), level, message, self._config.robot.name,
            self._stamp(), values))

    def _on_trajectory(self, data: bytes, info: dict) -> None:
        # timed from its receipt by the middleware, as a controller times it from its own
        received = info.get('received_timestamp') or self.get_clock().now().nanoseconds
        arrival = self._simulated_at(received)
        try:
            self._incoming.put_nowait((data, arrival))
            self._arrivals.append((arrival, time.monotonic()))
        except queue.Full:
            self._reject(TrajectoryRejected(
                'trajectories waiting to be taken in', TAKE_IN_QUEUE + 1,
                f'[0, {TAKE_IN_QUEUE}]', 'this one is refused'))

    def _simulated_at(self, ros_ns: int):
        """Return the simulated time of a ROS time [ns]; None as fast as possible."""
        factor = self._config.values['real_time_factor']
        if factor == 0.0:
            return None
        _, origin, ros = self._origin
        return origin + (ros_ns - ros) * 1e-9 * factor

    def _take_in(self) -> None:
        """Deserialize, check and sample each trajectory, away from the control loop.

        As the controller uses only the newest of the trajectories that came since its
        last cycle, a stamped one that a newer one already waits behind is checked (a bad
        one is refused with its report) but not sampled: it is superseded on arrival.
        """
        while True:
            waiting = [self._incoming.get()]
            while waiting[-1] is not None and not self._incoming.empty():
                waiting.append(self._incoming.get_nowait())
            for k, item in enumerate(waiting):
                if item is None:
                    return
                last = k == len(waiting) - 1 or waiting[k + 1] is None
                self._taken.append(self._taken_in(*item, newest=last))

    def _taken_in(self, data: bytes, arrival, newest: bool):
        """Return a trajectory prepared to start, SUPERSEDED, or the error refusing it.

        Only a stamped trajectory (one that continues a schedule, as the planner's moves
        back to back do) is superseded by a newer one; each trajectory to start on receipt
        is taken as it is, and refused with its own report if it must be.
        """
        try:
            stamp, reference = conversions.trajectory_from_cdr(data)
            stamped = bool(stamp) and arrival is not None
            if stamped:  # its time 0, as the controller takes it
                arrival = self._simulated_at(stamp)
            if stamped and not newest:
                self._session.simulator.check(reference, start=False)
                return SUPERSEDED
            return self._session.prepare(reference, arrival, stamped)
        except Exception as error:  # noqa: B902 - every refusal is reported by the loop
            return error

    def _start_taken(self) -> None:
        """Start (or report the refusal of) what was taken in and has arrived by now.

        A trajectory taken in before the simulation has come to its arrival (it waited for
        an earlier one) starts when it does.
        """
        dt = self._config.simulation.dt
        while self._taken:
            arrival = self._starts_at(self._taken[0])
            if arrival is not None and arrival > self._session.time + dt / 2:
                return
            item = self._taken.popleft()
            self._arrivals.popleft()
            if item is SUPERSEDED:
                self._counts['superseded'] += 1
                continue
            try:
                if isinstance(item, Exception):
                    raise item
                arrival = item['arrival']
                if (arrival is not None and not item['stamped'] and not self._session.moving
                        and self._session.time - arrival > LATE_START):
                    late = self._session.time - arrival
                    self.get_logger().warning(
                        f'a trajectory for the robot at rest starts {late * 1e3:.0f} ms after '
                        f'its receipt (taken in late: the CPU is short); it runs from its '
                        'beginning, that much later than its sender expects')
                self._session.start(item)
            except Exception as error:  # noqa: B902 - a callback must never raise
                self._reject(error)

    @staticmethod
    def _starts_at(item):
        """Return the simulated time a taken-in trajectory starts at (None: at once)."""
        return item['arrival'] if isinstance(item, dict) else None

    def _advance(self, steps: int):
        """Simulate ``steps`` steps, starting each trajectory taken in at its arrival."""
        dt = self._config.simulation.dt
        chunks = []
        while True:
            self._start_taken()
            if steps <= 0:
                break
            count = steps
            arrival = self._starts_at(self._taken[0]) if self._taken else None
            if arrival is not None:
                count = min(count, max(1, int(round((arrival - self._session.time) / dt))))
            chunks.append(self._session.advance(count))
            steps -= count
        if len(chunks) == 1:
            return chunks[0]
        return Chunk(*(np.concatenate([getattr(c, name) for c in chunks])
                       for name in ('t', 'position', 'velocity', 'torque', 'end_effector')),
                     sum((c.summaries for c in chunks), []), sum((c.faults for c in chunks), []))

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
        The tick after a late one does: the late one simulates its own steps only.
        """
        factor = self._config.values['real_time_factor']
        if factor == 0.0:
            return self._steps
        dt = self._config.simulation.dt
        wall, simulated, _ = self._origin
        due = int(round(((time.monotonic() - wall) * factor + simulated - self._session.time)
                        / dt))
        most = max(self._steps, int(CATCH_UP / dt))
        if due > most:
            self._set_origin(self._session.time + most * dt)
            self._lost += (due - most) * dt
            self.get_logger().warning(
                f'the simulation stalled: {(due - most) * dt:.3f} s of simulated time skipped '
                f'(more than CATCH_UP = {CATCH_UP:g} s behind the clock; '
                f'{self._lost:.3f} s so far)')
            return most
        if due > self._steps and not self._deferred:
            # The executor runs a due timer before a subscription that became ready in the
            # same wait: caught up at once, this tick would pass the receipt of a trajectory
            # whose callback has not run yet, and a robot at rest would start it that much
            # later (43 ms in a fresh-clone CI run, and the planner's next move, queued on
            # the time the first was sent, was refused as a far start). So a late tick
            # simulates its own steps only; the next one, after those callbacks, the rest.
            self._deferred = True
            return self._steps
        self._deferred = False
        return due

    def _on_tick(self) -> None:
        steps = self._steps_due()
        if self._arrivals and self._arrivals[0][0] is not None and not self._session.moving:
            # A trajectory arrived at a robot at rest and is being taken in: simulate up to
            # its arrival only (or not at all if that has passed), so that it starts there
            # and the simulation catches up then, unless it takes too long. (During a move
            # the trajectory continues from its arrival, see Session.start.)
            arrival, wall = self._arrivals[0]
            if time.monotonic() - wall <= HOLD:
                dt = self._config.simulation.dt
                steps = min(steps, max(0, int(round((arrival - self._session.time) / dt))))
        if steps <= 0:
            self._start_taken()
            return
        try:
            chunk = self._advance(steps)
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
            at = self._stamp(chunk.t[k])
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
