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

"""The planner node with transient-local durability: late bridges see a stamped plan."""

from bspline_pnp.ros.client import pose_message
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.srv import GetPlan
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_helpers import spin_until, start_node, stop_node
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros


def _pose(xyz):
    return pose_message(xyz)


EAC_START, EAC_GOAL = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)


def test_transient_local_keeps_the_last_plan_for_late_bridges_with_its_stamp(tmp_path):
    config = tmp_path / 'planner.yaml'
    config.write_text('planner_node:\n  ros__parameters:\n    durability: transient_local\n'
                      '    stamp_policy: now\n    start_delay: 0.1\n')
    rclpy.init()
    process = start_node('bspline_pnp.ros.planner_node', '-p', f'config_file:={config}')
    node = rclpy.create_node('late_bridge_test')
    try:
        client = node.create_client(GetPlan, 'plan_pick_place')
        assert client.wait_for_service(timeout_sec=30.0)
        future = client.call_async(GetPlan.Request(start=_pose(EAC_START),
                                                   goal=_pose(EAC_GOAL)))
        assert spin_until(node, future.done, 20.0) and len(future.result().plan.poses) == 5
        planned_start = future.result().plan.header.stamp
        spin_until(node, lambda: False, 0.5)
        late = []
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(JointTrajectory, 'joint_trajectory', late.append, qos)
        assert spin_until(node, lambda: late, 10.0)
        stamp = late[0].header.stamp
        assert (stamp.sec, stamp.nanosec) == (planned_start.sec, planned_start.nanosec)
        now = node.get_clock().now().nanoseconds
        assert stamp.sec * 10**9 + stamp.nanosec < now  # a late bridge sees it is stale
    finally:
        node.destroy_node()
        rclpy.shutdown()
        code, _, err = stop_node(process)
    assert code == 0, err


def test_the_service_waits_for_a_trajectory_subscriber_or_the_timeout():
    # A plan published on the volatile topic before anyone subscribes is executed by
    # nobody: with wait_for_subscribers the service appears only once one is matched.
    rclpy.init()
    process = start_node('bspline_pnp.ros.planner_node', '-p', 'wait_for_subscribers:=1',
                         '-p', 'subscriber_timeout:=60.0')
    late = start_node('bspline_pnp.ros.planner_node', '-r', '__ns:=/late', '-p',
                      'wait_for_subscribers:=1', '-p', 'subscriber_timeout:=1.0')
    node = rclpy.create_node('subscriber_wait_test')
    statuses = []
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: statuses.extend(
        m.status), 50)
    try:
        client = node.create_client(GetPlan, 'plan_pick_place')
        assert spin_until(node, lambda: any(
            s.name == '/planner_node: status' and '1 subscription(s) on' in s.message
            and s.message.startswith('waiting for')
            for s in statuses), 60.0)
        assert not client.service_is_ready()  # nobody subscribed: no service yet
        received = []
        node.create_subscription(JointTrajectory, 'joint_trajectory', received.append, 10)
        assert client.wait_for_service(timeout_sec=30.0)
        future = client.call_async(GetPlan.Request(start=_pose(EAC_START),
                                                   goal=_pose(EAC_GOAL)))
        assert spin_until(node, future.done, 20.0) and len(future.result().plan.poses) == 5
        assert spin_until(node, lambda: received, 10.0)  # the first plan is not lost
        # The other one had nobody in its namespace: after its timeout it serves, ERROR.
        assert spin_until(node, lambda: any(
            s.name == '/late/planner_node: status' and s.level == DiagnosticStatus.ERROR
            and 'missing /late/joint_trajectory subscribers (0 of 1)' in s.message
            for s in statuses), 30.0)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        results = [stop_node(p) for p in (process, late)]
    assert [code for code, _, _ in results] == [0, 0], [err for _, _, err in results]
