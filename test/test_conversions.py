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


"""Message conversions: the fast JointTrajectory builder against the generated constructors."""

from bspline_pnp.ros import conversions
from bspline_pnp.ros.pick_place import plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


def _outcome():
    settings = build_settings(load_values(), 'test')
    return plan_request(settings, PoseRequest('', (-0.35, 0.0, -0.8), (0, 0, 0, 1)),
                        PoseRequest('', (0.35, 0.0, -0.8), (0, 0, 0, 1)))


@pytest.mark.parametrize('effort', [False, True])
def test_trajectory_points_equal_the_constructors_and_survive_serialization(effort):
    outcome = _outcome()
    joints = outcome.result.joints
    message = conversions.joint_trajectory(outcome, 'base_link', 123, effort=effort)
    assert len(message.points) == len(joints.t)
    for k in (0, 1, len(joints.t) // 2, len(joints.t) - 1):
        total = int(round(float(joints.t[k]) * 1e9))
        last = k == len(joints.t) - 1
        expected = JointTrajectoryPoint(
            positions=joints.position[k].tolist(),
            velocities=[0.0] * 4 if last else joints.velocity[k].tolist(),
            accelerations=[0.0] * 4 if last else joints.acceleration[k].tolist(),
            effort=joints.effort[k].tolist() if effort else [],
            time_from_start=Duration(sec=total // 10 ** 9, nanosec=total % 10 ** 9))
        assert message.points[k] == expected
    copy = deserialize_message(serialize_message(message), JointTrajectory)
    assert copy == message
    assert copy.points[-1].time_from_start.nanosec == int(round(outcome.result.T * 1e9))
    np.testing.assert_array_equal(copy.points[7].positions, joints.position[7])
    assert list(copy.points[-1].velocities) == [0.0] * 4


def test_path_poses_equal_the_constructors_and_survive_serialization():
    outcome = _outcome()
    samples = outcome.result.cartesian.samples
    start_ns = 5 * 10 ** 9 + 7
    message = conversions.dense_path(outcome, 'base_link', start_ns)
    assert len(message.poses) == len(samples.t)
    k = len(samples.t) // 3
    pose = message.poses[k]
    expected = PoseStamped()
    expected.header.frame_id = 'base_link'
    expected.header.stamp = conversions.time_msg(start_ns + int(round(samples.t[k] * 1e9)))
    expected.pose.position.x, expected.pose.position.y, expected.pose.position.z = \
        samples.position[k].tolist()
    o = expected.pose.orientation
    o.x, o.y, o.z, o.w = np.asarray(outcome.orientation)[k].tolist()
    assert pose == expected
    copy = deserialize_message(serialize_message(message), Path)
    assert copy == message
    via = conversions.via_path(outcome, 'base_link', start_ns)
    assert deserialize_message(serialize_message(via), Path) == via
    np.testing.assert_allclose([[p.pose.position.x, p.pose.position.z] for p in via.poses],
                               outcome.result.cartesian.via_points[:, [0, 2]], atol=0)


def test_the_report_says_where_the_start_came_from():
    settings = build_settings(load_values(), 'test')
    start = PoseRequest('', (-0.35, 0.0, -0.8), (0, 0, 0, 1))
    goal = PoseRequest('', (0.35, 0.0, -0.8), (0, 0, 0, 1))
    at_start = settings.robot.inverse_kinematics(np.array([start.position]), np.eye(3)[None])[0]
    cases = [(plan_request(settings, start, goal), 'request, no robot state'),
             (plan_request(settings, start, goal, at_start),
              'request, checked against the robot state'),
             (plan_request(settings, None, goal, at_start), 'robot state')]
    for outcome, source in cases:
        values = {kv.key: kv.value for kv in conversions.success_report(
            outcome, 'delta', 0, 'a', 'b').status[0].values}
        assert outcome.start_source == source and values['start_source'] == source
        np.testing.assert_allclose(outcome.result.joints.position[0], cases[0][0].result.joints
                                   .position[0], atol=1e-9)


def test_the_report_carries_the_backward_travel_along_u():
    outcome = _outcome()
    values = {kv.key: kv.value for kv in conversions.success_report(
        outcome, 'delta', 0, 'a', 'b').status[0].values}
    overshoot = outcome.result.cartesian.u_overshoot
    assert float(values['u_overshoot']) == pytest.approx(overshoot, rel=1e-5)
    # the sampled path goes back along u before the pick by the same amount (dense samples)
    plan = outcome.result.cartesian
    dense = plan.evaluate(np.linspace(0.0, plan.T, 200001)).position
    u = (dense - plan.frame.origin) @ plan.frame.u_axis
    assert max(-u.min(), u.max() - plan.frame.b) == pytest.approx(overshoot, rel=1e-6)
    assert 0.002 < overshoot < 0.0023
