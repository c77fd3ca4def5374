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

"""Planner and simulator over DDS: a plan request ends in joint_states and a move report."""

import os
import signal
import time

from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros.client import PlanClient, pose_message
from bspline_pnp.ros.conversions import is_report, SIMULATOR_DIAGNOSTIC
from bspline_pnp.ros.simulator_node import CATCH_UP
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
import rclpy
from ros_helpers import start_node, stop_node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros


def _simulator_reports(reports):
    return [s for s in reports if is_report(s, SIMULATOR_DIAGNOSTIC)]


def test_a_plan_request_is_executed_and_reported(tmp_path):
    config = tmp_path / 'simulator.yaml'
    config.write_text('simulator_node:\n  ros__parameters:\n    real_time_factor: 0.0\n'
                      '    residual_window: 0.5\n')
    processes = [start_node('bspline_pnp.ros.planner_node'),
                 start_node('bspline_pnp.ros.simulator_node', '-p', f'config_file:={config}')]
    rclpy.init()
    client = PlanClient()
    states, reports, trajectories = [], [], []
    client.node.create_subscription(JointState, 'joint_states', states.append, 10)
    heard = client.node.create_subscription(DiagnosticArray, '/diagnostics',
                                            lambda m: reports.extend(m.status), 50)
    client.node.create_subscription(JointTrajectory, 'joint_trajectory', trajectories.append, 10)
    try:
        assert client.spin_until(lambda: len(states) > 3, time.monotonic() + 180)
        # The move reports are volatile, and at real_time_factor 0 the first one comes a
        # few ms after the plan: our reader must have matched the simulator's writer (and
        # the planner's) before the request (fresh-clone CI: it had not, and heard none).
        assert client.spin_until(lambda: heard.get_publisher_count() >= 2,
                                 time.monotonic() + 30)
        robot = load_robot('delta')
        home, _ = robot.forward_kinematics(robot.home[None])
        eac_start, eac_goal = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)
        for start, goal, count in ((tuple(home[0]), eac_start, 1), (eac_start, eac_goal, 2)):
            assert client.spin_until(lambda: client.node.count_subscribers(
                'joint_trajectory') >= 2, time.monotonic() + 30)
            result = client.call(pose_message(start), pose_message(goal), 20.0)
            assert result['status'] == 'planned', result
            assert client.spin_until(
                lambda: len([s for s in _simulator_reports(reports)
                             if s.message.startswith('move done')]) >= count,
                time.monotonic() + 30), [s.message for s in _simulator_reports(reports)]
            # At real_time_factor 0 the move is done long before its T on the wall clock,
            # by which the planner follows it (and finds the robot ahead of its path: the
            # outcome is aborted). Until the planner has decided, the next request would be
            # queued behind the move, and its trajectory would hold there first.
            assert client.wait_for_outcome(int(result['plan_id']), time.monotonic() + 30)
        done = [s for s in _simulator_reports(reports) if s.message.startswith('move done')]
        assert not [s for s in _simulator_reports(reports)
                    if s.level == DiagnosticStatus.ERROR]
        values = {kv.key: kv.value for kv in done[-1].values}
        assert float(values['T']) == pytest.approx(result['T'], abs=1e-6)
        assert float(values['window']) == pytest.approx(0.5, abs=2e-3)
        # The planner's default sends no effort: the simulator's feed-forward is the robot's
        # inverse dynamics of the reference, and it tracks the EAC within 1 mrad.
        assert trajectories and all(len(p.effort) == 0 for t in trajectories for p in t.points)
        assert float(values['tracking_error_max']) < 1e-3
        assert float(values['residual_u']) > 0.0 and 'peak_torque.arm_1' in values
        efforts = [max(abs(e) for e in s.effort) for s in states]
        assert len(states[-1].effort) == 4 and max(efforts) > 10.0  # holding needs 3.4
        assert list(states[-1].name) == list(robot.joint_names)
    finally:
        client.destroy()
        rclpy.shutdown()
        for process in processes:
            code, _, err = stop_node(process)
            assert code == 0, err


def test_a_stall_of_the_simulator_is_reported_not_hidden():
    # A stopped process (SIGSTOP) stalls beyond CATCH_UP: the time is skipped, and said so.
    process = start_node('bspline_pnp.ros.simulator_node')
    rclpy.init()
    client = PlanClient()
    states, reports = [], []
    client.node.create_subscription(JointState, 'joint_states', states.append, 10)
    client.node.create_subscription(DiagnosticArray, '/diagnostics',
                                    lambda m: reports.extend(m.status), 50)
    try:
        assert client.spin_until(lambda: len(states) > 3, time.monotonic() + 180)
        os.kill(process.pid, signal.SIGSTOP)
        time.sleep(CATCH_UP + 1.0)  # the stall itself: nothing to wait for but the clock
        os.kill(process.pid, signal.SIGCONT)

        def skipped():
            return [s for s in reports if s.name.endswith(': status') and
                    float({kv.key: kv.value for kv in s.values}.get('time_skipped', 0)) > 0]
        assert client.spin_until(lambda: skipped(), time.monotonic() + 10)
        status = skipped()[-1]
        assert status.level == DiagnosticStatus.WARN and 'skipped' in status.message
        lost = float({kv.key: kv.value for kv in status.values}['time_skipped'])
        assert 0.5 < lost < 2.0, lost  # the stall less what was caught up
    finally:
        client.destroy()
        rclpy.shutdown()
        code, _, err = stop_node(process)
        assert code == 0, err
    assert 'the simulation stalled' in err and 's of simulated time skipped' in err


def test_a_trajectory_received_during_a_stall_starts_at_its_receipt():
    # Fresh-clone CI: after a stall the executor ran the overdue tick before the waiting
    # trajectory's callback, and the tick caught up past its receipt at once: the robot at
    # rest started the move 43 ms after its receipt, and the planner's next move, queued
    # on the time the first was sent, was refused. The executor's order is reproduced
    # here by calling the two callbacks in it, on a node that does not spin; a late tick
    # now leaves its catch-up to the next.
    from bspline_pnp.ros.simulator_node import SimulatorNode
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import JointTrajectoryPoint
    from builtin_interfaces.msg import Duration
    rclpy.init()
    node = SimulatorNode()
    try:
        session, dt = node._session, node._config.simulation.dt
        wall, simulated, ros_ns = node._origin
        stall = 0.05  # the clock 50 ms ahead of the simulation
        node._origin = (wall - stall, simulated, ros_ns - int(stall * 1e9))
        now_ns = node.get_clock().now().nanoseconds
        received_ns = now_ns - 30_000_000  # 30 ms ago, during the stall
        robot = load_robot('delta')
        home = [float(v) for v in robot.home]
        message = JointTrajectory(joint_names=list(robot.joint_names), points=[
            JointTrajectoryPoint(positions=[home[0] + 0.002 * k] + home[1:],
                                 time_from_start=Duration(nanosec=10_000_000 * k))
            for k in range(11)])
        began = session.time
        node._on_tick()  # first in the executor's order: the overdue timer
        assert session.time - began == pytest.approx(node._steps * dt)  # its own steps only
        node._on_trajectory(serialize_message(message), {'received_timestamp': received_ns})
        arrival = node._arrivals[0][0]
        assert arrival > session.time  # received after where the late tick left it
        started = []
        start = session.start
        session.start = lambda item: (started.append(session.time), start(item))
        deadline = time.monotonic() + 30
        while not started and time.monotonic() < deadline:
            node._on_tick()  # catches up while the take-in thread works
            time.sleep(dt)
        assert started and started[0] == pytest.approx(arrival, abs=dt)
    finally:
        node.destroy_node()
        rclpy.shutdown()
