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

"""The client pairs each answer with the planner's report however late the report comes.

A stand-in server in this process answers at once and publishes the report of each plan
``delay`` seconds later (a starved machine: CI saw a report 0.8 s and an answer 2.7 s
after the request). The planner node itself is tested in test_planner_node.
"""

import sys
import threading
import time

from bspline_pnp.ros import conversions
from bspline_pnp.ros.client import call, PlanClient, pose_message
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.srv import GetPlan
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import read_output, ROOT, start_process, stop_node

pytestmark = pytest.mark.ros


class LateServer:
    """Serve plan_pick_place; publish each plan's report ``delay`` [s] after its answer."""

    def __init__(self, delay):
        self.node = rclpy.create_node('late_planner')
        self.delay, self.plans = delay, 0
        self.reports = self.node.create_publisher(DiagnosticArray, '/diagnostics', QoSProfile(
            depth=50, reliability=ReliabilityPolicy.RELIABLE))
        self.node.create_service(GetPlan, 'plan_pick_place', self.answer)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def answer(self, request, response):
        self.plans += 1
        values = [('start', conversions.pose_text(request.start)),
                  ('goal', conversions.pose_text(request.goal)),
                  ('node', self.node.get_fully_qualified_name()), ('plan_id', str(self.plans))]
        report = DiagnosticArray(status=[DiagnosticStatus(
            name=f'{self.node.get_fully_qualified_name()}: {conversions.DIAGNOSTIC_NAME}',
            message='planned', values=[KeyValue(key=k, value=v) for k, v in values])])
        if self.delay is not None:
            timer = []

            def publish():
                timer[0].cancel()
                self.reports.publish(report)
            timer.append(self.node.create_timer(self.delay, publish))
        response.plan.poses = [PoseStamped(), PoseStamped()]
        response.plan.poses[1].header.stamp.sec = 1
        return response

    def close(self):
        self.executor.shutdown()
        self.thread.join(timeout=5.0)
        self.node.destroy_node()


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_a_report_later_than_a_second_is_still_paired_with_its_answer(ros):
    server, client = LateServer(delay=1.2), PlanClient()
    try:
        moves = client.call_all([(pose_message(None), pose_message((0.1, 0.0, -0.8))),
                                 (pose_message(None), pose_message((0.2, 0.0, -0.8)))], 10.0)
    finally:
        client.destroy()
        server.close()
    assert [m['plan_id'] for m in moves] == [1.0, 2.0], moves
    assert all(m['status'] == 'planned' and m['round_trip'] > 1.2 for m in moves), moves


def test_an_answer_whose_report_never_comes_says_so_by_the_deadline(ros):
    server, client = LateServer(delay=None), PlanClient()
    try:
        [move] = client.call_all([(pose_message(None), pose_message((0.1, 0.0, -0.8)))], 1.5)
    finally:
        client.destroy()
        server.close()
    assert move['status'] == 'planned' and 'plan_id' not in move, move
    assert move['reason'] == 'no report of this plan on /diagnostics within 1.5 s', move
    assert move['round_trip'] < 3.0, move


#: A robot's joint_states beside a server that never reports, as a process of its own
#: (``call`` initializes and shuts down rclpy in this one).
SILENT_CELL = f"""
import signal, sys
sys.path.insert(0, {str(ROOT / 'test')!r})
import rclpy
from sensor_msgs.msg import JointState
from test_client import LateServer
rclpy.init()
server = LateServer(delay=None)
states = server.node.create_publisher(JointState, 'joint_states', 10)
server.node.create_timer(0.02, lambda: states.publish(JointState(
    name=['arm_1', 'arm_2', 'arm_3', 'tool_rotation'], position=[0.5, 0.5, 0.5, 0.0])))
print('serving', flush=True)
signal.sigwait([signal.SIGINT])
server.close()
"""


def test_a_robot_move_whose_report_never_comes_is_a_timeout_that_says_why():
    cell = start_process([sys.executable, '-c', SILENT_CELL])
    try:
        deadline = time.monotonic() + 60.0
        while 'serving' not in read_output(cell)[0]:  # up (a bound, not a pause)
            assert cell.poll() is None and time.monotonic() < deadline, read_output(cell)
            time.sleep(0.05)
        result = call(None, [(0.1, 0.0, -0.8)], timeout=10.0)
    finally:
        stop_node(cell)
    assert result['status'] == 'timeout', result
    assert result['reason'] == 'no report of this plan on /diagnostics within 10 s', result
