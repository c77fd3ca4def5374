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

"""The planner node over DDS: the drive-bridge contract, bad requests, parameters, load."""

import math
import time

from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros.client import pose_message
from bspline_pnp.ros.conversions import DIAGNOSTIC_NAME, is_report
from bspline_pnp.ros.pick_place import NO_STATE, plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import check_trajectory_contract, jtc_rejection, resident_memory, spin_until, \
    start_node, stop_node
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros

EAC_START, EAC_GOAL = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)
#: The goal of the barrier's marker move, which no test asks for otherwise.
MARKER = (0.2, 0.05, -0.8)


def _first_from(items: list, found):
    """Return a search for the first of ``items`` from their present end that found() says.

    Each call looks only at what came since the last one.
    """
    cursor = [len(items)]

    def search():
        while cursor[0] < len(items):
            if found(items[cursor[0]]):
                return cursor[0]
            cursor[0] += 1
        return None
    return search


class Harness:
    """A test node: a drive-bridge subscriber, a diagnostics listener and a service client."""

    def __init__(self):
        self.node = rclpy.create_node('planner_node_test')
        self.robot = load_robot('delta')  # the planner's default robot, for the barrier
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.trajectories, self.paths, self.reports = [], [], []
        self.node.create_subscription(JointTrajectory, 'joint_trajectory',
                                      self.trajectories.append, qos)
        self.node.create_subscription(Path, 'planned_path', self.paths.append, qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.reports.extend(
                                          s for s in m.status if is_report(s, DIAGNOSTIC_NAME)),
                                      qos)
        self.statuses = []  # the node's periodic status reports: (stamp [s], status)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.statuses.extend(
                                          (_seconds(m.header.stamp), s) for s in m.status
                                          if s.name.endswith(': status')), qos)
        self.client = self.node.create_client(GetPlan, 'plan_pick_place')
        self.parameters = AsyncParameterClient(self.node, 'planner_node')

    def wait_ready(self):
        assert self.client.wait_for_service(timeout_sec=30.0)
        assert spin_until(self.node, lambda: all(
            self.node.count_publishers(t) >= 1 for t in (
                'joint_trajectory', 'planned_path')), 30.0)
        # A trajectory received means the planner has matched this subscription too, so its
        # status counts it from here on, whichever test runs first.
        self.barrier()

    def call(self, start, goal, timeout=20.0):
        future = self.client.call_async(GetPlan.Request(start=start, goal=goal))
        assert spin_until(self.node, future.done, timeout)
        return future.result().plan

    def barrier(self):
        """Plan a marker move and wait for its trajectory and report; count what came first.

        Each topic arrives in order from its one writer, so once the marker's messages are
        here, whatever an earlier request published is here too: no fixed wait.

        Returns:
            The numbers of trajectories and of plan reports received before the marker's.
        """
        robot = self.robot
        text = f'position {MARKER!r}'

        def is_marker_trajectory(message):
            tool, _ = robot.forward_kinematics(np.array(message.points[-1].positions)[None])
            return np.allclose(tool[0], MARKER, atol=1e-9)

        def is_marker_report(status):
            return any(kv.key == 'goal' and text in kv.value for kv in status.values)

        def is_marker_path(message):
            return np.allclose([getattr(message.poses[-1].pose.position, a) for a in 'xyz'],
                               MARKER, atol=1e-9)

        # each list is searched once, from where it stood before the marker was sent (a
        # scan of everything at every poll took minutes after the 1,600-request load)
        marker_trajectory, marker_report, marker_path = (
            _first_from(items, found) for items, found in (
                (self.trajectories, is_marker_trajectory), (self.reports, is_marker_report),
                (self.paths, is_marker_path)))
        assert len(self.call(_pose(EAC_START), _pose(MARKER)).poses) == 5
        assert spin_until(self.node, lambda: marker_trajectory() is not None
                          and marker_report() is not None and marker_path() is not None, 20.0)
        count_t, count_r = marker_trajectory(), marker_report()
        # the marker is not counted
        del self.trajectories[count_t], self.reports[count_r], self.paths[marker_path()]
        return count_t, count_r

    def set_parameters(self, **values):
        future = self.parameters.set_parameters([Parameter(k, value=v) for k, v in
                                                 values.items()])
        assert spin_until(self.node, future.done, 10.0)
        return [r.successful for r in future.result().results]


@pytest.fixture(scope='module')
def planner():
    rclpy.init()
    process = start_node('bspline_pnp.ros.planner_node')
    harness = Harness()
    try:
        harness.wait_ready()
        yield harness, process
    finally:
        harness.node.destroy_node()
        rclpy.shutdown()
        code, _, err = stop_node(process)
        assert code == 0, err
    # Every plan of this module came without a joint state: that standing warning is
    # logged once (rclpy's logger is not called for it again), each plan's own warnings
    # as they come.
    assert err.count(NO_STATE) == 1 and err.count('normalized') >= 1, err[-2000:]


def _pose(xyz, quaternion=(0.0, 0.0, 0.0, 1.0), frame=''):
    pose = pose_message(xyz, frame)
    q = pose.pose.orientation
    q.x, q.y, q.z, q.w = quaternion
    return pose


def _seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def _since(stamp, origin):
    """Seconds from origin to stamp, exact to the nanosecond."""
    return ((stamp.sec - origin.sec) * 10**9 + stamp.nanosec - origin.nanosec) * 1e-9


def _expect_success(harness, start, goal):
    before_t, before_r = len(harness.trajectories), len(harness.reports)
    plan = harness.call(start, goal)
    assert len(plan.poses) == 5
    # The topics follow the response; a second trajectory would come before the marker's.
    assert harness.barrier() == (before_t + 1, before_r + 1)
    assert len(harness.trajectories) == before_t + 1
    new = harness.reports[before_r:]
    assert [s.level for s in new] in ([DiagnosticStatus.OK], [DiagnosticStatus.WARN])
    return plan, harness.trajectories[-1], new[0]


def test_one_trajectory_per_request_that_keeps_the_drive_contract(planner):
    harness, _ = planner
    plan, trajectory, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    settings = build_settings(load_values(), 'test')
    times = check_trajectory_contract(trajectory, settings.robot.joint_names)
    expected = plan_request(settings, PoseRequest('', EAC_START, (0, 0, 0, 1)),
                            PoseRequest('', EAC_GOAL, (0, 0, 0, 1))).result
    positions = np.array([p.positions for p in trajectory.points])
    assert np.max(np.abs(positions - expected.joints.position)) < 1e-12
    q_ik = settings.robot.inverse_kinematics(expected.cartesian.samples.position,
                                             np.tile(np.eye(3), (len(times), 1, 1)))
    assert np.max(np.abs(positions - q_ik)) < 1e-12
    offsets = np.array([_since(p.header.stamp, plan.header.stamp) for p in plan.poses])
    assert np.allclose(offsets, expected.cartesian.via_times, atol=1e-9)
    assert times[-1] == pytest.approx(offsets[-1], abs=1e-9)
    assert _seconds(trajectory.header.stamp) == 0.0  # stamp policy 'zero': start on receipt
    values = {kv.key: kv.value for kv in report.values}
    assert values['binding_limit'] == 'arm_1.torque' and float(values['lambda']) == 28.0
    assert 'peak_torque.arm_1' in values and float(values['plan_time']) > 0.0
    assert len(harness.paths[-1].poses) == len(times)


BAD_REQUESTS = [
    ('start.position.x', _pose((math.nan, 0.0, -0.8)), _pose(EAC_GOAL)),
    ('goal.position.z', _pose(EAC_START), _pose((0.35, 0.0, math.inf))),
    ('frame_id', _pose(EAC_START, frame='world'), _pose(EAC_GOAL)),
    # a start with a zero quaternion asks for "from the robot's state", unknown here
    ('no JointState of the robot', _pose(EAC_START, (0.0, 0.0, 0.0, 0.0)), _pose(EAC_GOAL)),
    ('norm', _pose(EAC_START, (0.0, 0.0, 0.0, 0.5)), _pose(EAC_GOAL)),
    ('norm', _pose(EAC_START), _pose(EAC_GOAL, (0.0, 0.0, 0.0, 2.0))),
    ('orientation.w', _pose(EAC_START, (0.0, 0.0, 0.0, math.nan)), _pose(EAC_GOAL)),
    ('tilt', _pose(EAC_START, (1.0, 0.0, 0.0, 0.0)), _pose(EAC_GOAL)),
    ('unreachable', _pose(EAC_START), _pose((0.0, 0.0, -1.5))),
    ('singularity', _pose(EAC_START), _pose((0.54, 0.0, -0.9))),
]


@pytest.mark.parametrize('needle, start, goal', BAD_REQUESTS,
                         ids=[f'{i}-{b[0]}' for i, b in enumerate(BAD_REQUESTS)])
def test_bad_request_gives_empty_plan_error_report_and_no_trajectory(planner, needle, start,
                                                                     goal):
    harness, process = planner
    before_t, before_r = len(harness.trajectories), len(harness.reports)
    plan = harness.call(start, goal)
    assert harness.barrier() == (before_t, before_r + 1)
    assert len(plan.poses) == 0
    assert len(harness.trajectories) == before_t
    errors = [s for s in harness.reports[before_r:] if s.level == DiagnosticStatus.ERROR]
    assert len(errors) == 1 and needle in errors[0].message
    assert process.poll() is None
    _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))  # the next one works


def test_a_violated_joint_limit_is_an_error_and_the_policy_can_change_back(planner):
    harness, _ = planner
    assert harness.set_parameters(policy='paper') == [True]
    before_t, before_r = len(harness.trajectories), len(harness.reports)
    assert len(harness.call(_pose(EAC_START), _pose(EAC_GOAL)).poses) == 0
    assert harness.set_parameters(policy='both') == [True]  # so that the marker plans
    assert harness.barrier() == (before_t, before_r + 1)
    assert len(harness.trajectories) == before_t
    assert 'arm_1 torque' in harness.reports[-1].message
    _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))


def test_short_and_vertical_moves_plan_by_default_and_the_paper_table_refuses_them(planner):
    harness, _ = planner
    short, vertical = _pose((-0.3, 0.0, -0.8)), _pose((-0.35, 0.0, -0.7))  # lambda 2 and 0
    for goal, lam in ((short, '2'), (vertical, '0')):
        _, _, report = _expect_success(harness, _pose(EAC_START), goal)
        values = {kv.key: kv.value for kv in report.values}
        assert values['lambda'] == lam and values['k_source'] == 'default'
    assert harness.set_parameters(table='paper') == [True]
    try:
        for goal, needle in ((short, 'lambda = '), (vertical, 'a vertical-only move')):
            before_t, before_r = len(harness.trajectories), len(harness.reports)
            assert len(harness.call(_pose(EAC_START), goal).poses) == 0
            assert harness.barrier() == (before_t, before_r + 1)
            message = harness.reports[-1].message
            assert needle in message and '[5, 42]' in message and 'optimize' in message
    finally:
        assert harness.set_parameters(table='default') == [True]


def test_slightly_off_quaternion_is_normalized_with_a_warning(planner):
    harness, _ = planner
    _, _, report = _expect_success(harness, _pose(EAC_START, (0.0, 0.0, 0.0, 1.001)),
                                   _pose(EAC_GOAL))
    assert report.level == DiagnosticStatus.WARN and 'normalized' in report.message


def test_start_equal_to_goal_is_a_single_point_at_rest(planner):
    harness, _ = planner
    plan, trajectory, _ = _expect_success(harness, _pose(EAC_START), _pose(EAC_START))
    assert len(trajectory.points) == 1
    stamps = {(p.header.stamp.sec, p.header.stamp.nanosec) for p in plan.poses}
    assert len(stamps) == 1


def test_set_parameters_is_validated_and_applies_from_the_next_plan(planner):
    harness, _ = planner
    assert harness.set_parameters(eta=1.5) == [False]
    assert harness.set_parameters(height=-0.01) == [False]
    assert harness.set_parameters(v_max=0.0) == [False]
    assert harness.set_parameters(period=0.0) == [False]
    assert harness.set_parameters(robot='hexapod') == [False]
    assert harness.set_parameters(durability='transient_local') == [False]  # read-only
    _, _, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    assert {kv.key: kv.value for kv in report.values}['lambda'] == '28'
    assert harness.set_parameters(height=0.02) == [True]
    _, _, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    assert {kv.key: kv.value for kv in report.values}['lambda'] == '35'
    assert harness.set_parameters(height=0.025) == [True]
    described = harness.parameters.describe_parameters(['eta'])
    assert spin_until(harness.node, described.done, 10.0)
    descriptor = described.result().descriptors[0]
    assert descriptor.type == ParameterType.PARAMETER_DOUBLE
    assert 'lift-off' in descriptor.description


def test_eight_clients_with_200_requests_each(planner):
    harness, process = planner
    clients = [harness.node.create_client(GetPlan, 'plan_pick_place') for _ in range(8)]
    for client in clients:
        assert client.wait_for_service(timeout_sec=10.0)
    rss_before = resident_memory(process.pid)
    goals = [(0.1 + 0.02 * i, 0.05 * (i % 3), -0.8) for i in range(8)]
    counts = [0] * 8
    pending = {}
    answers = []

    def send(i):
        request = GetPlan.Request(start=_pose(EAC_START), goal=_pose(goals[i]))
        pending[i] = clients[i].call_async(request)

    for i in range(8):
        send(i)
    deadline = time.monotonic() + 600.0
    while any(c < 200 for c in counts):
        assert time.monotonic() < deadline, f'answers so far: {counts}'
        rclpy.spin_once(harness.node, timeout_sec=0.05)
        for i, future in list(pending.items()):
            if future.done():
                poses = future.result().plan.poses
                answers.append((i, len(poses), _since(poses[-1].header.stamp,
                                                      poses[0].header.stamp)))
                counts[i] += 1
                del pending[i]
                if counts[i] < 200:
                    send(i)
    rss_after = resident_memory(process.pid)
    print(f'planner_node resident memory: {rss_before / 2**20:.1f} MiB before, '
          f'{rss_after / 2**20:.1f} MiB after 1600 requests')
    assert len(answers) == 1600 and all(n == 5 for _, n, _ in answers)
    for i in range(8):  # every client got the same, correct answer for its goal
        durations = {round(d, 9) for j, _, d in answers if j == i}
        assert len(durations) == 1
    assert process.poll() is None
    assert rss_after - rss_before < 30 * 2**20
    harness.barrier()  # the load's topics have all arrived: none spill into the next test


def test_a_path_leaving_the_workspace_mid_move_is_refused(planner):
    harness, _ = planner
    assert harness.set_parameters(height=0.45, out_of_domain='optimize') == [True, True]
    try:
        before_t, before_r = len(harness.trajectories), len(harness.reports)
        plan = harness.call(_pose((-0.3, 0.0, -0.8)), _pose((0.3, 0.0, -0.8)), timeout=60.0)
    finally:
        assert harness.set_parameters(height=0.025, out_of_domain='error') == [True, True]
    assert harness.barrier() == (before_t, before_r + 1)
    assert len(plan.poses) == 0 and len(harness.trajectories) == before_t
    assert 'unreachable' in harness.reports[-1].message
    assert 't = ' in harness.reports[-1].message  # the sample time of the first bad pose
    _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))


def test_effort_is_sent_only_when_asked_for(planner):
    harness, _ = planner
    names = build_settings(load_values(), 'test').robot.joint_names
    _, plain, _ = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    assert all(len(p.effort) == 0 for p in plain.points)
    assert jtc_rejection(plain, names) is None  # a position-interface controller takes it
    assert harness.set_parameters(effort='feed_forward') == [True]
    try:
        _, with_effort, _ = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    finally:
        assert harness.set_parameters(effort='none') == [True]
    assert all(len(p.effort) == 4 for p in with_effort.points)
    assert 'effort' in jtc_rejection(with_effort, names)
    assert jtc_rejection(with_effort, names, effort_interface=True) is None
    assert harness.set_parameters(effort='torque') == [False]


def test_shaping_is_a_parameter_and_the_report_says_so(planner):
    harness, _ = planner
    _, plain, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    assert harness.set_parameters(shaping='zvd') == [True]
    try:
        _, shaped, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    finally:
        assert harness.set_parameters(shaping='none') == [True]
    values = {kv.key: kv.value for kv in report.values}
    assert values['shaping'] == 'zvd' and float(values['shaper_delay']) == pytest.approx(
        0.05, rel=1e-3)
    assert 0.0 < float(values['path_deviation']) < 0.02
    duration = shaped.points[-1].time_from_start  # the report prints 6 digits of T
    assert duration.sec + duration.nanosec * 1e-9 == pytest.approx(float(values['T']),
                                                                   rel=1e-5)
    assert float(values['T']) > 0.2
    assert len(shaped.points) > len(plain.points)
    assert harness.set_parameters(shaping='zvdd') == [False]


def test_point_tolerance_sends_fewer_points_and_the_report_counts_them(planner):
    harness, _ = planner
    _, plain, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    assert harness.set_parameters(point_tolerance=1e-5) == [True]
    try:
        _, sparse, report = _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
        # with feed-forward effort in the points the controller would not use the quintic
        assert harness.set_parameters(effort='feed_forward') == [False]
    finally:
        assert harness.set_parameters(point_tolerance=0.0) == [True]
    values = {kv.key: kv.value for kv in report.values}
    assert int(values['points']) == len(sparse.points) < len(plain.points) / 10
    assert int(values['samples']) == len(plain.points)
    assert sparse.points[-1] == plain.points[-1]


def test_status_is_reported_every_period(planner):
    harness, _ = planner
    before = len(harness.statuses)

    def mine():
        return [(t, s) for t, s in harness.statuses[before:]
                if s.name == '/planner_node: status']
    assert spin_until(harness.node, lambda: len(mine()) >= 3, 20.0)
    # three reports stamped (by the planner, when it sent them) two periods (1 s) apart:
    # periodic, not a burst; arrival times would measure the delivery, not the node
    stamps = [t for t, _ in mine()[-3:]]
    assert stamps[-1] - stamps[0] >= 2 * 0.9, stamps
    mine = [s for _, s in mine()]
    values = {kv.key: kv.value for kv in mine[-1].values}
    assert values['robot'] == 'delta_default' and int(values['plans']) >= 1
    assert values['trajectory_subscribers'] == '1'  # this test's subscription, matched
    assert mine[-1].level == DiagnosticStatus.WARN  # no joint_states in this test
    assert 'no joint state' in mine[-1].message


def test_every_published_trajectory_keeps_the_controller_rules(planner):
    """Each kind of trajectory the node sends (plain, at rest, with effort, shaped, sparse)."""
    harness, _ = planner
    names = build_settings(load_values(), 'test').robot.joint_names
    before = len(harness.trajectories)
    _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
    _expect_success(harness, _pose(EAC_START), _pose(EAC_START))
    for name, value, default in (('effort', 'feed_forward', 'none'), ('shaping', 'zvd', 'none'),
                                 ('point_tolerance', 1e-5, 0.0)):
        assert harness.set_parameters(**{name: value}) == [True]
        try:
            _expect_success(harness, _pose(EAC_START), _pose(EAC_GOAL))
        finally:
            assert harness.set_parameters(**{name: default}) == [True]
    sent = harness.trajectories[before:]
    assert len(sent) == 5
    for message in sent:
        effort = any(len(p.effort) for p in message.points)
        check_trajectory_contract(message, names, effort_interface=effort)
