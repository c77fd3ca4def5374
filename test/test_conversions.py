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


"""Message conversions: the serialized trajectory and path against rclpy's serialization."""

from bspline_pnp.ros import conversions
from bspline_pnp.ros.pick_place import plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from helpers import compiled_again
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy._rclpy_pybind11 import RMWError
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


def _outcome():
    settings = build_settings(load_values(), 'test')
    return plan_request(settings, PoseRequest('', (-0.35, 0.0, -0.8), (0, 0, 0, 1)),
                        PoseRequest('', (0.35, 0.0, -0.8), (0, 0, 0, 1)))


def _padding_free(data: bytes, reference: bytes) -> bool:
    """Whether data equals rclpy's serialization but for padding and trailing capacity.

    rclpy leaves alignment padding uninitialized and reserves room for the alignment of
    empty sequences at the end; ours writes zeros and nothing more.
    """
    differ = [i for i in range(len(data)) if data[i] != reference[i]]
    return len(reference) >= len(data) and all(data[i] == 0 for i in differ)


@pytest.mark.parametrize('effort', [False, True])
@pytest.mark.parametrize('frame', ['base_link', 'b', 'abc', ''])
def test_the_serialized_trajectory_is_what_rclpy_makes_of_the_message(effort, frame):
    outcome = _outcome()
    points = conversions.trajectory_points(outcome)
    names = list(outcome.result.joints.names)
    nanoseconds = np.rint(points.t * 1e9).astype(np.int64)
    expected = JointTrajectory(
        header=Header(frame_id=frame, stamp=conversions.time_msg(123_456_789_012)),
        joint_names=names, points=[JointTrajectoryPoint(
            positions=q.tolist(), velocities=qd.tolist(), accelerations=qdd.tolist(),
            effort=tau.tolist() if effort else [],
            time_from_start=Duration(sec=int(ns // 10 ** 9), nanosec=int(ns % 10 ** 9)))
            for q, qd, qdd, tau, ns in zip(points.position, points.velocity,
                                           points.acceleration, points.effort, nanoseconds)])
    data = conversions.joint_trajectory(outcome, frame, 123_456_789_012, effort=effort)
    assert isinstance(data, bytes)
    copy = deserialize_message(data, JointTrajectory)
    assert copy == expected
    assert _padding_free(data, serialize_message(expected))
    assert list(copy.points[-1].velocities) == [0.0] * 4
    assert copy.points[-1].time_from_start.nanosec == int(round(outcome.result.T * 1e9))
    stamp, reference = conversions.trajectory_from_cdr(data)  # the simulator's reader
    assert stamp == 123_456_789_012
    np.testing.assert_array_equal(reference.position, points.position)


@pytest.mark.parametrize('frame', ['base_link', 'b', 'abc', '', 'bäse'])
def test_the_serialized_path_is_what_rclpy_makes_of_the_message(frame):
    outcome = _outcome()
    samples = outcome.result.cartesian.samples
    start_ns = 5 * 10 ** 9 + 7
    stamps = start_ns + np.rint(samples.t * 1e9).astype(np.int64)
    poses = [PoseStamped(header=Header(frame_id=frame, stamp=conversions.time_msg(int(at))),
                         pose=Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                                   orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))
             for at, p, q in zip(stamps, samples.position.tolist(),
                                 np.asarray(outcome.orientation).tolist())]
    expected = Path(header=Header(frame_id=frame, stamp=conversions.time_msg(start_ns)),
                    poses=poses)
    data = conversions.dense_path(outcome, frame, start_ns)
    assert deserialize_message(data, Path) == expected
    assert _padding_free(data, serialize_message(expected))
    via = conversions.via_path(outcome, frame, start_ns)
    assert via.poses[0] == expected.poses[0]  # P1 is the first sample
    np.testing.assert_allclose([[p.pose.position.x, p.pose.position.z] for p in via.poses],
                               outcome.result.cartesian.via_points[:, [0, 2]], atol=0)
    assert deserialize_message(serialize_message(via), Path) == via


def test_a_via_path_filled_again_is_the_one_built_anew():
    settings = build_settings(load_values(), 'test')
    other = plan_request(settings, PoseRequest('', (0.0, 0.1, -0.8), (0, 0, 0, 1)),
                         PoseRequest('', (0.2, -0.1, -0.85), (0, 0, 0.5, 0.8660254037844386)))
    reused = conversions.via_path(_outcome(), 'first', 1)
    poses = list(reused.poses)
    again = conversions.via_path(other, 'base_link', 7 * 10 ** 9 + 3, into=reused)
    assert again is reused and all(a is b for a, b in zip(again.poses, poses))
    assert again == conversions.via_path(other, 'base_link', 7 * 10 ** 9 + 3)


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


def test_the_warm_up_compiles_every_writer_a_plan_uses():
    count, again = compiled_again(['bspline_pnp.ros.cdr_kernels'], """
        from bspline_pnp.ros import conversions
        from bspline_pnp.ros.pick_place import plan_request, PoseRequest
        from bspline_pnp.ros.planner_settings import build_settings, load_values
        conversions.warm_up()
        """, """
        outcome = plan_request(
            build_settings(load_values(), 'test'),
            PoseRequest('', (-0.3, 0.1, -0.85), (0, 0, 0, 1)),
            PoseRequest('', (0.3, -0.1, -0.8), (0, 0, 0.3826834, 0.9238795)))
        for effort in (False, True):
            for tolerance in (0.0, 1e-4):
                conversions.joint_trajectory(outcome, 'base', 0, effort, tolerance)
        conversions.dense_path(outcome, 'base', 5)
        """)
    assert count >= 2 and again == []


def test_a_trajectory_or_path_without_points_is_what_rclpy_makes_of_it():
    points = conversions.Points(*(np.zeros((0, 4)) for _ in range(5)))
    data = conversions.trajectory_cdr(['a', 'bc'], 'base', 3 * 10 ** 9 + 1, points)
    expected = JointTrajectory(header=Header(frame_id='base', stamp=conversions.time_msg(
        3 * 10 ** 9 + 1)), joint_names=['a', 'bc'])
    assert deserialize_message(data, JointTrajectory) == expected
    assert _padding_free(data, serialize_message(expected))
    data = conversions.path_cdr('map', 5, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    expected = Path(header=Header(frame_id='map', stamp=conversions.time_msg(5)))
    assert deserialize_message(data, Path) == expected
    assert _padding_free(data, serialize_message(expected))
