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

"""Beside a robot driver: the README's worked example with the stand-in driver.

``bringup --no-simulator`` starts the planner only; ``examples/stand_in_driver.py``
publishes joint_states and executes the trajectory, as a robot driver would. The planner
plans from the driver's state, and refuses, with the number, a state that is stale (the
driver stopped) or comes from two publishers.
"""

import json
import os
import signal
import subprocess
import sys

from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros.conversions import DIAGNOSTIC_NAME, EXECUTION_NAME, is_report
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.srv import GetPlan
import numpy as np
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import ROOT, spin_until, start_process, stop_node
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.ros
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
ROBOT = load_robot('delta')


def _pose(xyz=None):
    pose = PoseStamped()
    if xyz is not None:  # None: the message default, "from the robot's state"
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = xyz
        pose.pose.orientation.w = 1.0
    return pose


class Cell:
    """A bring-up without simulator, the stand-in driver, and a client."""

    def __init__(self, *driver_args):
        self.bringup = start_process([sys.executable, '-m', 'bspline_pnp.tools.cli',
                                      'bringup', '--no-simulator'])
        self.driver = start_process([sys.executable,
                                     str(ROOT / 'examples' / 'stand_in_driver.py'),
                                     *driver_args])
        self.node = rclpy.create_node('driver_test')
        self.states, self.reports = [], []
        self.node.create_subscription(JointState, 'joint_states', self.states.append, RELIABLE)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.reports.extend(m.status), RELIABLE)
        self.client = self.node.create_client(GetPlan, 'plan_pick_place')

    def call(self, goal, start=None):
        future = self.client.call_async(GetPlan.Request(start=_pose(start), goal=_pose(goal)))
        assert spin_until(self.node, future.done, 30.0)
        return future.result().plan

    def last_refusal(self, before):
        assert spin_until(self.node, lambda: any(
            is_report(s, DIAGNOSTIC_NAME) and s.level == DiagnosticStatus.ERROR
            for s in self.reports[before:]), 10.0)
        return [s for s in self.reports[before:] if is_report(s, DIAGNOSTIC_NAME)][-1].message

    def close(self):
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        code, out, err = stop_node(self.bringup, timeout=30)
        stop_node(self.driver)
        return code, out, err


@pytest.fixture
def cell(request):
    rclpy.init()
    made = Cell(*getattr(request, 'param', ()))
    try:
        yield made
    finally:
        rclpy.try_shutdown()
        made.close()


def _outcome(cell, plan_id):
    assert spin_until(cell.node, lambda: any(
        is_report(s, EXECUTION_NAME) and {kv.key: kv.value for kv in s.values}['plan_id']
        == str(plan_id) for s in cell.reports), 20.0)
    return next(s for s in cell.reports if is_report(s, EXECUTION_NAME)
                and {kv.key: kv.value for kv in s.values}['plan_id'] == str(plan_id))


def test_beside_a_driver_plans_from_its_state_and_refuses_a_stale_or_doubled_one(cell):
    assert cell.client.wait_for_service(timeout_sec=60.0)
    assert spin_until(cell.node, lambda: len(cell.states) > 5, 30.0)
    home_tool, _ = ROBOT.forward_kinematics(ROBOT.home[None])
    goal = tuple(float(v) for v in home_tool[0] + [0.1, 0.0, 0.0])
    assert len(cell.call(goal).poses) == 5  # from the driver's state
    target = ROBOT.inverse_kinematics(np.array([goal]), np.eye(3)[None],
                                      seed=ROBOT.home)[0]
    assert spin_until(cell.node, lambda: np.allclose(cell.states[-1].position, target,
                                                     atol=1e-6), 10.0)
    report = _outcome(cell, 1)  # followed to its end on the driver's joint_states
    assert report.level == DiagnosticStatus.OK and report.message.startswith('executed')
    # A second publisher of joint_states: refused, both named.
    other = cell.node.create_publisher(JointState, 'joint_states', RELIABLE)
    seen = len(cell.reports)
    assert spin_until(cell.node, lambda: any(  # the planner sees both (its status says)
        s.name == '/planner_node: status' and {kv.key: kv.value for kv in s.values}[
            'joint_state_publishers'] == '2' for s in cell.reports[seen:]), 10.0)
    before = len(cell.reports)
    assert len(cell.call(home_tool[0].tolist()).poses) == 0
    message = cell.last_refusal(before)
    assert 'joint_states publishers' in message and '/stand_in_driver' in message
    assert '/driver_test' in message
    cell.node.destroy_publisher(other)
    seen = len(cell.reports)
    assert spin_until(cell.node, lambda: any(
        s.name == '/planner_node: status' and {kv.key: kv.value for kv in s.values}[
            'joint_state_publishers'] == '1' for s in cell.reports[seen:]), 10.0)
    # The driver stops (SIGSTOP): its last state ages past state_timeout (0.5 s).
    os.kill(cell.driver.pid, signal.SIGSTOP)
    try:
        spin_until(cell.node, lambda: False, 1.0)  # the stimulus: 1 s without a state
        before = len(cell.reports)
        assert len(cell.call(home_tool[0].tolist()).poses) == 0
        message = cell.last_refusal(before)
        assert 'joint state age' in message and 'state_timeout' in message
        assert spin_until(cell.node, lambda: any(
            s.name == '/planner_node: status' and s.level == DiagnosticStatus.WARN
            and 'stale' in s.message for s in cell.reports[before:]), 10.0)
    finally:
        os.kill(cell.driver.pid, signal.SIGCONT)
    count = len(cell.states)
    assert spin_until(cell.node, lambda: len(cell.states) > count + 5, 10.0)
    assert len(cell.call(home_tool[0].tolist()).poses) == 5  # back: planned again
    assert _outcome(cell, 2).message.startswith('executed')
    # Moves back to back on the driver: the second is queued on the first (its
    # continuation is stamped, and the driver takes it from its stamp).
    goals = [home_tool[0] + [0.15, 0.05, 0.0], home_tool[0] + [-0.1, -0.05, 0.0]]
    run = subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', 'call',
                          *(word for goal in goals for word in
                            ('--goal', *(f'{v:.6f}' for v in goal))), '--json'],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    moves = json.loads(run.stdout)['moves']
    assert [m['status'] for m in moves] == ['executed', 'executed'], moves
    assert moves[1]['start_source'] == 'the goal of plan 3', moves
    code, out, err = cell.close()
    started = [line for line in out.splitlines() if 'started' in line]
    assert len(started) == 1 and 'planner_node' in started[0]  # no simulator
    assert code == 0, out + err
    assert 'Traceback' not in err


@pytest.mark.parametrize('cell', [('--time-constant', '0.5')], indirect=True)
def test_a_driver_that_lags_is_reported_aborted_and_call_exits_4(cell):
    # A sluggish drive (a first-order lag of 0.5 s): far from the goal at T + goal_time
    assert cell.client.wait_for_service(timeout_sec=60.0)
    assert spin_until(cell.node, lambda: len(cell.states) > 5, 30.0)
    home_tool, _ = ROBOT.forward_kinematics(ROBOT.home[None])
    goal = [float(v) for v in home_tool[0] + [0.3, 0.0, 0.0]]
    run = subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', 'call', '--goal',
                          *(f'{v:.6f}' for v in goal), '--json'], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 4, run.stdout + run.stderr
    data = json.loads(run.stdout)
    assert data['status'] == 'aborted', data
    report = _outcome(cell, 1)
    values = {kv.key: kv.value for kv in report.values}
    assert report.level == DiagnosticStatus.ERROR and values['outcome'] == 'aborted'
    assert values['joint'] and float(values['error']) > 0.1  # which joint, by how much
