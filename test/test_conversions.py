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
from rclpy._rclpy_pybind11 import RMWError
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


def _random_trajectory(rng, lengths=None):
    """Make a JointTrajectory with random names (odd lengths: padding), times, arrays."""
    n = int(rng.integers(1, 7))
    names = [('j' * int(rng.integers(1, 6))) + str(k) for k in range(n)]
    count = int(rng.integers(1, 40))
    optional = ('velocities', 'accelerations', 'effort')
    given = {field: bool(rng.integers(0, 2)) for field in optional}
    if lengths is not None:  # that field in every point, one of the wrong length
        given[lengths[1]] = True
    points = []
    for k in range(count):
        arrays = {'positions': rng.normal(size=n).tolist()}
        for field, present in given.items():
            arrays[field] = rng.normal(size=n).tolist() if present else []
        if lengths is not None and k == lengths[0]:
            arrays[lengths[1]] = rng.normal(size=lengths[2]).tolist()
        points.append(JointTrajectoryPoint(
            **arrays, time_from_start=Duration(sec=k // 7, nanosec=int(rng.integers(0, 10**9)))))
    message = JointTrajectory(joint_names=names, points=points)
    message.header.frame_id = 'f' * int(rng.integers(0, 5))
    message.header.stamp.sec = int(rng.integers(0, 2**31))
    message.header.stamp.nanosec = int(rng.integers(0, 10**9))
    return message


def _same_reference(a, b):
    assert a.names == b.names
    for field in ('t', 'position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert (a.effort is None) == (b.effort is None)
    if a.effort is not None:
        np.testing.assert_array_equal(a.effort, b.effort)


def test_the_serialized_trajectory_reads_as_the_deserialized_message():
    # The simulator reads the middleware's bytes directly; it must give what rclpy's
    # deserialization and the message conversion give, padding and empty arrays included.
    rng = np.random.default_rng(7)
    for _ in range(200):
        message = _random_trajectory(rng)
        data = serialize_message(message)
        assert conversions._parse_trajectory(data) is not None  # the direct reading
        stamp, reference = conversions.trajectory_from_cdr(data)
        assert stamp == message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        _same_reference(reference, conversions.reference_from_message(message))


@pytest.mark.parametrize('field', ['positions', 'velocities', 'effort'])
def test_a_serialized_point_of_the_wrong_length_is_refused_as_the_message_is(field):
    from bspline_pnp.simulation.closed_loop import TrajectoryRejected
    rng = np.random.default_rng(3)
    message = _random_trajectory(rng, lengths=(2, field, 9))
    data = serialize_message(message)
    with pytest.raises(TrajectoryRejected) as direct:
        conversions.trajectory_from_cdr(data)
    with pytest.raises(TrajectoryRejected) as converted:
        conversions.reference_from_message(message)
    assert str(direct.value) == str(converted.value)
    assert f'points[2].{field} length' in str(direct.value)


def test_bytes_that_do_not_parse_go_through_rclpy():
    message = _random_trajectory(np.random.default_rng(5))
    data = serialize_message(message)
    cut = data[:len(data) // 2]
    assert conversions._parse_trajectory(cut) is None
    assert conversions._parse_trajectory(data[:40] + b'\xff' * 8) is None
    with pytest.raises(RMWError, match='failed to deserialize'):  # rclpy refuses it too
        conversions.trajectory_from_cdr(cut)
