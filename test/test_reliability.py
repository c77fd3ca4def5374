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

"""Reliability: each defect of the hardening campaign, and seeded fuzz of both nodes.

Every test here failed before its fix. The ROS tests start the nodes as child processes
in the private network namespace of ``make test``; each is bounded in time.
"""

import math
import os
import resource
import signal
import subprocess
import sys
import time

from bspline_pnp.common.errors import ConfigurationError, DomainError, InvalidRequestError
from bspline_pnp.common.yaml_files import read_yaml
from bspline_pnp.motion.lookup import paper_table
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.config import load_robot, robot_file
from bspline_pnp.ros import conversions
from bspline_pnp.ros.conversions import is_report, SIMULATOR_DIAGNOSTIC
from bspline_pnp.ros.planner_settings import build_settings, load_values
from bspline_pnp.simulation.closed_loop import Reference, Session, TrajectoryRejected
from bspline_pnp.simulation.settings import build_config, load_values as simulator_values
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from helpers import run_cli
from mcap.exceptions import EndOfFile
from mcap.records import Message
from mcap.stream_reader import StreamReader
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_helpers import bag_messages, planner_has_state, read_output, ROOT, spin_until, \
    start_node, start_process, stop_node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

EAC_START, EAC_GOAL = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


# Simulator, without ROS ---------------------------------------------------------------

@pytest.fixture(scope='module')
def simulator_config():
    return build_config(simulator_values(), 'test')


def _reference(robot, positions, times=None, velocity=None):
    positions = np.asarray(positions, dtype=float)
    times = np.linspace(0.0, 0.5, len(positions)) if times is None else np.asarray(times)
    zeros = np.zeros_like(positions)
    return Reference(tuple(robot.joint_names), times, positions,
                     zeros if velocity is None else np.asarray(velocity), zeros, None)


def test_simulator_refuses_points_beyond_the_joint_limits(simulator_config):
    # Item 2: an arm driven to 1.67 and 2.6 rad against its 1.4 rad limit was executed.
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    home = np.asarray(simulator_config.home)
    far = np.array([home, home + [1.1, 0, 0, 0], home + [2.0, 0, 0, 0]])
    with pytest.raises(TrajectoryRejected) as error:
        session.submit(_reference(robot, far))
    high = robot.limits.array('position')[0, 1]
    assert error.value.name == 'arm_1 position' and error.value.value == pytest.approx(
        home[0] + 2.0)
    assert f'{high:.6g}' in error.value.allowed and 'the worst of 2 points' in str(error.value)
    fast = np.array([home, home])
    velocity = np.zeros((2, 4))
    velocity[1, 2] = 2.0 * robot.limits.array('velocity')[2]
    with pytest.raises(TrajectoryRejected, match='arm_3 velocity'):
        session.submit(_reference(robot, fast, velocity=velocity))
    assert not session.executing


def test_simulator_state_never_becomes_non_finite(simulator_config, monkeypatch):
    # Item 2: once NaN, the state stayed NaN and was published; now the move stops and the
    # robot holds its last finite state, and the next trajectory executes normally.
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    session.advance(10)
    before = session.simulator.q.copy()
    goal = np.asarray(simulator_config.home) + [0.05, 0.0, 0.0, 0.0]
    session.submit(_reference(robot, np.linspace(simulator_config.home, goal, 50)))
    original = session.simulator.step_many

    def poisoned(q_ref, qd_ref, feed_forward):
        q, qd, tau, acc, saturated = original(q_ref, qd_ref, feed_forward)
        q[len(q) // 2:] = np.nan
        return q, qd, tau, acc, saturated

    monkeypatch.setattr(session.simulator, 'step_many', poisoned)
    chunk = session.advance(20)
    assert chunk.faults and 'non-finite' in chunk.faults[0] and 'stopped' in chunk.faults[0]
    assert np.all(np.isfinite(chunk.position)) and not session.executing
    np.testing.assert_array_equal(session.simulator.q, before)
    monkeypatch.setattr(session.simulator, 'step_many', original)
    chunk = session.advance(10)
    assert not chunk.faults and np.all(np.isfinite(chunk.position))
    session.submit(_reference(robot, np.linspace(session.simulator.q, goal, 50)))
    assert session.executing


def test_simulator_limits_the_duration_and_the_points(simulator_config):
    # Item 3: one 1,000 s two-point trajectory froze joint_states for 5 s and took 580 MB.
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    home = np.asarray(simulator_config.home)
    with pytest.raises(TrajectoryRejected, match=r'duration = 1000\.0 .*\[0, 60\] s'):
        session.submit(_reference(robot, [home, home], times=[0.0, 1000.0]))
    many = simulator_config.simulation.max_points + 1
    with pytest.raises(TrajectoryRejected, match=r'points = 100001 .*max_points'):
        session.submit(_reference(robot, np.tile(home, (many, 1)),
                                  times=np.arange(many) * 1e-4))
    assert not session.executing


def test_simulator_settings_apply_at_once_or_are_refused(simulator_config):
    # Item 10: start_tolerance := 5.0 was accepted and ignored.
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    away = np.asarray(simulator_config.home) + [0.05, 0.0, 0.0, 0.0]
    with pytest.raises(TrajectoryRejected, match='start distance'):
        session.submit(_reference(robot, [away, away]))
    values = dict(simulator_config.values, start_tolerance=5.0)
    session.update(build_config(values, 'test', robot).simulation)
    session.submit(_reference(robot, [away, away]))
    assert session.executing
    with pytest.raises(InvalidRequestError, match='dt'):
        session.update(build_config(dict(values, dt=0.0005), 'test', robot).simulation)


def test_second_campaign_efforts_beyond_the_torque_limits_are_refused_at_receipt(
        simulator_config):
    # Campaign 2, item 1: efforts of 1e308, 1e5 and 2000 wedged the simulator (tool at 658
    # rad with no fault at all) until a restart.
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    home = np.asarray(simulator_config.home)
    limit = robot.limits.array('torque')
    for effort in (1e308, 1e5, 2000.0):
        with pytest.raises(TrajectoryRejected, match='effort') as error:
            session.submit(Reference(tuple(robot.joint_names), np.array([0.0, 0.5]),
                                     np.array([home, home]), np.zeros((2, 4)),
                                     np.zeros((2, 4)), np.full((2, 4), effort)))
        assert error.value.value == effort and 'torque limit' in error.value.allowed
    assert not session.executing
    within = np.tile(0.5 * limit, (2, 1))
    session.submit(Reference(tuple(robot.joint_names), np.array([0.0, 0.5]),
                             np.array([home, home]), np.zeros((2, 4)), np.zeros((2, 4)),
                             within))
    assert session.executing


def test_second_campaign_a_hard_stop_holds_the_state_inside_the_limits(simulator_config,
                                                                       monkeypatch):
    # Campaign 2, item 1: whatever drives it, the simulated state stays inside the joint
    # limits: past a limit the move stops at the last state inside them (a hard stop) and
    # the next valid trajectory executes without a restart.
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    session.advance(10)
    before = session.simulator.q.copy()
    goal = np.asarray(simulator_config.home) + [0.05, 0.0, 0.0, 0.0]
    session.submit(_reference(robot, np.linspace(simulator_config.home, goal, 50)))
    original = session.simulator.step_many
    high = robot.limits.array('position')[3, 1]

    def runaway(q_ref, qd_ref, feed_forward):
        q, qd, tau, acc, saturated = original(q_ref, qd_ref, feed_forward)
        q[len(q) // 2:, 3] = high + 1.0
        return q, qd, tau, acc, saturated

    monkeypatch.setattr(session.simulator, 'step_many', runaway)
    chunk = session.advance(20)
    assert chunk.faults and 'tool_rotation reached its hard stop' in chunk.faults[0]
    bounds = robot.limits.array('position')
    assert np.all((chunk.position >= bounds[:, 0]) & (chunk.position <= bounds[:, 1]))
    np.testing.assert_array_equal(session.simulator.q, before)
    assert not session.executing
    monkeypatch.setattr(session.simulator, 'step_many', original)
    session.submit(_reference(robot, np.linspace(session.simulator.q, goal, 50)))
    chunk = session.advance(600)  # the 0.5 s move, then holding
    assert not chunk.faults and np.max(np.abs(chunk.position[-1] - goal)) < 0.01


def test_second_campaign_the_motion_between_the_points_is_checked(simulator_config):
    # Campaign 2, item 2: two in-limit points with accelerations 300 and 3000 were executed
    # as "move done" while the quintic through them took arm_1 to 1.84 rad (limit 1.4).
    robot = simulator_config.robot
    session = Session(robot, simulator_config.simulation, simulator_config.home)
    home = np.asarray(simulator_config.home)
    acceleration = np.zeros((2, 4))
    acceleration[:, 0] = (300.0, 3000.0)
    with pytest.raises(TrajectoryRejected) as error:
        session.submit(Reference(tuple(robot.joint_names), np.array([0.0, 0.5]),
                                 np.array([home, home]), np.zeros((2, 4)), acceleration, None))
    assert error.value.name in ('arm_1 interpolated position', 'arm_1 interpolated velocity')
    assert 'between the points' in str(error.value) and not session.executing
    velocity = np.zeros((2, 4))
    velocity[0, 3] = 0.9 * robot.limits.array('velocity')[3]  # the tool overshoots its speed
    acceleration = np.zeros((2, 4))
    acceleration[0, 3] = 3000.0
    with pytest.raises(TrajectoryRejected, match='tool_rotation interpolated'):
        session.submit(Reference(tuple(robot.joint_names), np.array([0.0, 0.5]),
                                 np.array([home, home]), velocity, acceleration, None))


def test_second_campaign_home_outside_the_joint_limits_is_refused(tmp_path):
    # Campaign 2, item 4: a home beyond the limits (robot or simulator file) started the
    # simulator wedged.
    text = open(robot_file('delta'), encoding='utf-8').read()
    path = tmp_path / 'robot.yaml'
    path.write_text(text + 'home: [2.0, 0.5236, 0.5236, 0.0]\n', encoding='utf-8')
    with pytest.raises(ConfigurationError) as error:
        load_robot(str(path))
    assert error.value.key == 'home' and 'arm_1 within its limits [-0.7, 1.4]' in str(
        error.value)
    with pytest.raises(ConfigurationError) as error:
        build_config(dict(simulator_values(), home=[0.5236, 0.5236, 0.5236, 9.0]), 'test')
    assert error.value.key == 'home' and 'tool_rotation within its limits' in str(error.value)


def test_second_campaign_a_yaml_bomb_is_refused_quickly_and_briefly(tmp_path):
    # Campaign 2, item 7: a few kB of nested aliases (10^9 strings) froze the planner for
    # 126 s; parsing took 0.12 s, the cost was the repr of the value in the error message.
    lines = ['a: &a [' + ', '.join(['"lol"'] * 9) + ']']
    for previous, name in zip('abcdefgh', 'bcdefghi'):
        lines.append(f'{name}: &{name} [' + ', '.join([f'*{previous}'] * 9) + ']')
    bomb = tmp_path / 'bomb.yaml'
    bomb.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    began = time.monotonic()
    with pytest.raises(ConfigurationError) as error:
        read_yaml(str(bomb))
    assert 'once its aliases are expanded' in str(error.value) and '100,000' in str(error.value)
    with pytest.raises(ConfigurationError) as error:
        load_robot(str(bomb))
    run = run_cli('plan', '--robot', str(bomb), '--start', '0', '0', '-0.8', '--goal', '0.1',
                  '0', '-0.8', '--height', '0.02')
    assert run.returncode == 2 and 'aliases' in run.stderr
    assert time.monotonic() - began < 20.0  # seconds, against minutes before the fix
    # A value made of shared references prints briefly whatever it stands for.
    shared = ['lol'] * 9
    for _ in range(8):
        shared = [shared] * 9
    message = str(ConfigurationError('f.yaml', 'robot', shared, 'a name'))
    assert len(message) < 400 and '...' in message
    # ... and an ordinary file with aliases still loads.
    fine = tmp_path / 'fine.yaml'
    fine.write_text('base: &b {x: 1}\nother: *b\n', encoding='utf-8')
    assert read_yaml(str(fine)) == {'base': {'x': 1}, 'other': {'x': 1}}


@pytest.mark.parametrize('key', ['forearm', 'upper_arm', 'base_radius'])
def test_second_campaign_a_huge_length_is_a_configuration_error(tmp_path, key):
    # Campaign 2, item 10: forearm: 1e+300 gave an OverflowError traceback.
    lines = open(robot_file('delta'), encoding='utf-8').read().splitlines()
    changed = [f'{line.split(":")[0]}: 1.0e+300' if line.strip().startswith(f'{key}:')
               else line for line in lines]
    assert changed != lines
    path = tmp_path / 'robot.yaml'
    path.write_text('\n'.join(changed) + '\n', encoding='utf-8')
    with pytest.raises(ConfigurationError) as error:
        load_robot(str(path))
    assert error.value.key == f'geometry.{key}' and '1e+06' in error.value.allowed


# Planner settings and refusals, without ROS --------------------------------------------

@pytest.mark.parametrize('key, value, needle', [
    ('eta', 1.0, 'double in (0, 1)'),
    ('eta', 0.4, 'the table default was made for it'),
    ('w_a', 0.3, 'the table default was made for it'),
    ('v_max', 1e-9, 'double in [0.001'),
    ('v_max', 1e-3, 'samples (T / period)'),
    ('period', 1e-9, 'double in [0.0001'),
])
def test_settings_that_can_never_plan_are_refused(key, value, needle):
    # Item 11: these were accepted, and every plan failed afterwards.
    values = dict(load_values(), **{key: value})
    with pytest.raises(ConfigurationError) as error:
        build_settings(values, 'test')
    assert needle in str(error.value)
    build_settings(dict(values, out_of_domain='optimize', **{key: load_values()[key]}), 'test')


@pytest.mark.parametrize('robot', ['delta', 'scara'])
@pytest.mark.parametrize('period', [0.02, 0.05, 0.1])
def test_the_largest_periods_plan(robot, period):
    # Item 11: periods of 0.05-0.1 s made every plan fail with a false branch flip; the
    # joint limits are still checked at 1 ms between the coarse samples.
    values = dict(load_values(), robot=robot, period=period)
    settings = build_settings(values, 'test')
    move = settings.robot.reference_move
    from bspline_pnp.robots.plan import plan_for_robot
    coarse = plan_for_robot(settings.robot, move['start'], move['goal'], move['height'],
                            settings.limits, period=period)
    fine = plan_for_robot(settings.robot, move['start'], move['goal'], move['height'],
                          settings.limits)
    assert coarse.T == pytest.approx(fine.T, rel=1e-12)
    assert np.diff(coarse.joints.t).max() <= period * (1 + 1e-9)


def test_refusals_say_what_is_wrong():
    # Item 12: a pure tool turn was called "a vertical-only move"; a point array of the
    # wrong length was called "non-finite values".
    # (Both are planned from the default table; the paper's, lambda 5-42, refuses them.)
    with pytest.raises(DomainError, match='a pure tool turn'):
        plan((0.0, 0.0, -0.8, 0.0), (0.0, 0.0, -0.8, 1.0), 0.025, PAPER_LIMITS,
             table=paper_table())
    with pytest.raises(DomainError, match='a vertical-only move'):
        plan((0.0, 0.0, -0.8), (0.0, 0.0, -0.7), 0.025, PAPER_LIMITS, table=paper_table())
    message = JointTrajectory(joint_names=['arm_1', 'arm_2', 'arm_3', 'tool_rotation'])
    message.points = [JointTrajectoryPoint(positions=[0.5, 0.5, 0.5, 0.0]),
                      JointTrajectoryPoint(positions=[0.5, 0.5, 0.5],
                                           time_from_start=Duration(sec=1))]
    with pytest.raises(TrajectoryRejected) as error:
        conversions.reference_from_message(message)
    assert error.value.name == 'points[1].positions length' and error.value.value == 3
    assert '4 (one per joint_names)' in str(error.value)


def test_limit_errors_name_the_worst_sample_and_how_many_exceed():
    # Item 14: the EAC at the Eq. 26 T needs 116.98 N m on arm 1, over at 28 samples; the
    # error named the first sample over the limit (100.8 N m).
    from bspline_pnp.common.errors import JointLimitError
    from bspline_pnp.robots.plan import plan_for_robot
    robot = load_robot('delta')
    with pytest.raises(JointLimitError) as error:
        plan_for_robot(robot, EAC_START, EAC_GOAL, 0.025, PAPER_LIMITS, policy='paper',
                       torque_headroom=0.0, table=paper_table())
    assert error.value.joint == 'arm_1' and error.value.count == 28
    assert abs(error.value.value) == pytest.approx(116.98, abs=0.01)


def test_the_cli_plans_and_simulates_with_the_nodes_torque_headroom():
    # Item 16: `simulate` planned at the full torque limit and clipped 8 steps of the EAC.
    import json
    run = run_cli('simulate', '--json')
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert summary['saturated_steps'] == 0
    node = build_settings(load_values(), 'test')
    move = node.robot.reference_move
    from bspline_pnp.robots.plan import plan_for_robot
    expected = plan_for_robot(node.robot, move['start'], move['goal'], move['height'],
                              PAPER_LIMITS, torque_headroom=node.torque_headroom)
    assert summary['T'] == pytest.approx(expected.T, rel=1e-12)


# Over DDS ------------------------------------------------------------------------------

def _pose(values, frame=''):
    pose = PoseStamped()
    pose.header.frame_id = frame
    (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z,
     pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z,
     pose.pose.orientation.w) = (float(v) for v in values)
    return pose


class Probe:
    """A test node: service client with a deep queue, reports, trajectories."""

    def __init__(self, name, namespace='/', trajectories=True):
        self.node = rclpy.create_node(name, namespace=namespace)
        self.client = self.node.create_client(GetPlan, 'plan_pick_place', qos_profile=RELIABLE)
        self.reports, self.trajectories, self.paths = [], [], []
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.reports.extend(m.status), RELIABLE)
        if trajectories:  # a subscriber the planner's wait_for_subscribers counts
            self.node.create_subscription(JointTrajectory, 'joint_trajectory',
                                          self.trajectories.append, RELIABLE)
        self.node.create_subscription(Path, 'planned_path', self.paths.append, RELIABLE)

    def ready(self, topics=('joint_trajectory', 'planned_path')):
        assert self.client.wait_for_service(timeout_sec=60.0)
        assert spin_until(self.node, lambda: all(
            self.node.count_publishers(t) >= 1 for t in topics), 30.0)

    def call(self, start, goal, timeout=20.0):
        future = self.client.call_async(GetPlan.Request(start=start, goal=goal))
        assert spin_until(self.node, future.done, timeout)
        return future.result().plan

    def named(self, suffix):
        return [s for s in self.reports if s.name.endswith(suffix)]

    def close(self):
        self.node.destroy_node()


@pytest.fixture
def ros():
    rclpy.init()
    try:
        yield
    finally:
        rclpy.try_shutdown()


def _stopped_cleanly(process):
    code, out, err = stop_node(process, timeout=30)
    assert code == 0, out + err
    assert 'Traceback' not in err, err
    return out, err


@pytest.mark.ros
def test_second_campaign_a_robot_change_forgets_the_old_robots_state(ros):
    # Campaign 2, item 5: after `robot` was changed at runtime, the old robot's joint state
    # was read as the new robot's joints.
    from sensor_msgs.msg import JointState
    planner = start_node('bspline_pnp.ros.planner_node')
    probe = Probe('reliability_robot_change')
    try:
        probe.ready()
        delta = load_robot('delta')
        publisher = probe.node.create_publisher(JointState, 'joint_states', RELIABLE)
        state = JointState(name=list(delta.joint_names), position=[float(v) for v in delta.home])
        from_state = _pose([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # zero quaternion: from the state
        home_tool, _ = delta.forward_kinematics(delta.home[None])
        goal = _pose([*(home_tool[0] + [0.1, 0.0, 0.0]), 0.0, 0.0, 0.0, 1.0])

        def planned_from_state():
            publisher.publish(state)
            rclpy.spin_once(probe.node, timeout_sec=0.05)
            return len(probe.call(from_state, goal).poses) == 5
        assert spin_until(probe.node, planned_from_state, 30.0)  # the state has arrived
        parameters = AsyncParameterClient(probe.node, 'planner_node')
        future = parameters.set_parameters([Parameter('robot', value='scara')])
        assert spin_until(probe.node, future.done, 10.0)
        assert future.result().results[0].successful
        scara = load_robot('scara')
        scara_tool, _ = scara.forward_kinematics(scara.home[None])
        goal = _pose([*(scara_tool[0] + [0.0, -0.05, 0.0]), 0.0, 0.0, 0.0, 1.0])
        before = len(probe.named('plan_pick_place'))
        assert len(probe.call(from_state, goal).poses) == 0
        assert spin_until(probe.node, lambda: len(probe.named('plan_pick_place')) > before, 10.0)
        assert 'no JointState of the robot' in probe.named('plan_pick_place')[-1].message
    finally:
        probe.close()
        _stopped_cleanly(planner)


@pytest.mark.ros
def test_parameters_as_ros_users_write_them(ros):
    # Issue 24: `-p v_max:=3` was refused as an integer, and the simulator's `home` could
    # not be set at all ("expecting type 'BYTE_ARRAY'": its default [] had no element type).
    planner = start_node('bspline_pnp.ros.planner_node', '-p', 'v_max:=3', '-p',
                         'path_tolerance:=[1, 1, 1, 1]')
    home = '[0.5, 0.5, 0.5, 0.0]'
    simulator = start_node('bspline_pnp.ros.simulator_node', '-p', f'home:={home}')
    probe = Probe('reliability_parameters', trajectories=False)
    try:
        values = {}
        for node, names in (('planner_node', ['v_max', 'path_tolerance']),
                            ('simulator_node', ['home'])):
            client = AsyncParameterClient(probe.node, node)
            assert client.wait_for_services(timeout_sec=60.0)
            future = client.get_parameters(names)
            assert spin_until(probe.node, future.done, 10.0)
            for name, value in zip(names, future.result().values):
                values[name] = (value.double_value if name == 'v_max'
                                else list(value.double_array_value))
        assert values == {'v_max': 3.0, 'path_tolerance': [1.0] * 4,
                          'home': [0.5, 0.5, 0.5, 0.0]}
        states = []
        probe.node.create_subscription(JointState, 'joint_states', states.append, RELIABLE)
        assert spin_until(probe.node, lambda: states, 30.0)
        np.testing.assert_allclose(states[-1].position, [0.5, 0.5, 0.5, 0.0], atol=1e-3)
    finally:
        probe.close()
        _stopped_cleanly(planner)
        _stopped_cleanly(simulator)


@pytest.mark.ros
def test_one_parameter_file_for_a_namespaced_cell(ros, tmp_path):
    # Issue 24: config_file refused a combined multi-node file and namespaced keys.
    cell = tmp_path / 'cell.yaml'
    cell.write_text('/**:\n  ros__parameters:\n    use_sim_time: false\n'
                    '    real_time_factor: 1.0\n'
                    '/cell1/planner_node:\n  ros__parameters:\n    v_max: 3\n'
                    '/cell1:\n  simulator_node:\n    ros__parameters:\n'
                    '      residual_window: 0.3\n')
    for given in (('-p', f'config_file:={cell}'), ('--params-file', str(cell))):
        started = [start_node(f'bspline_pnp.ros.{name}', '-r', '__ns:=/cell1', *given)
                   for name in ('planner_node', 'simulator_node')]
        probe = Probe('reliability_cell_file', trajectories=False)
        try:
            values = []
            for node, name in (('/cell1/planner_node', 'v_max'),
                               ('/cell1/simulator_node', 'residual_window')):
                client = AsyncParameterClient(probe.node, node)
                assert client.wait_for_services(timeout_sec=60.0)
                future = client.get_parameters([name])
                assert spin_until(probe.node, future.done, 10.0)
                values.append(future.result().values[0].double_value)
            assert values == [3.0, 0.3], given
        finally:
            probe.close()
            for process in started:
                _stopped_cleanly(process)


#: Pose values (x, y, z, qx, qy, qz, qw) that no plan may accept: each a start or a goal.
BAD_VALUES = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e9, 5.0, -5.0]


def _malformed(rng):
    """One request that must be refused (its start or goal, or both, is bad)."""
    good_start = [*EAC_START, 0.0, 0.0, 0.0, 1.0]
    good_goal = [*EAC_GOAL, 0.0, 0.0, 0.0, 1.0]
    kind = int(rng.integers(6))
    pose = list(good_goal)
    if kind == 0:  # a non-finite or absurd coordinate
        pose[int(rng.integers(3))] = float(rng.choice(BAD_VALUES))
    elif kind == 1:  # a non-finite quaternion component
        pose[3 + int(rng.integers(4))] = float(rng.choice(BAD_VALUES[:3]))
    elif kind == 2:  # a quaternion far from unit norm
        pose[3:] = list(rng.normal(size=4) * float(rng.choice([1e-3, 3.0, 100.0])))
    elif kind == 3:  # tilted tool for a yaw-only robot
        angle = float(rng.uniform(0.1, 3.0))
        pose[3:] = [math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2)]
    elif kind == 4:  # outside the workspace
        pose[:3] = list(rng.uniform(-3.0, 3.0, 3) + [0.0, 0.0, 2.0])
    frame = 'not_the_base' if kind == 5 else ''
    return _pose(good_start), _pose(pose, frame)


@pytest.mark.ros
def test_planner_fuzz_pipelined_burst_and_transient_local(ros, tmp_path):
    # 300 malformed requests (seeded) each get an empty plan and an ERROR report and no
    # trajectory; item 5: 64 pipelined requests are all answered (campaign 2, item 8: 150
    # pipelined gave 102 answers, the rest dropped silently: now 300 of 300); correct
    # requests work
    # throughout.
    planner = start_node('bspline_pnp.ros.planner_node')
    probe = Probe('reliability_probe')
    try:
        probe.ready()
        rng = np.random.default_rng(2026)
        before = len(probe.trajectories)
        for k in range(300):
            start, goal = _malformed(rng)
            assert len(probe.call(start, goal).poses) == 0, (k, goal)
            if k % 100 == 99:
                assert len(probe.call(_pose([*EAC_START, 0, 0, 0, 1]),
                                      _pose([*EAC_GOAL, 0, 0, 0, 1])).poses) == 5, \
                    read_output(planner)[1][-3000:]
        assert spin_until(probe.node, lambda: len(probe.named('plan_pick_place')) >= 303, 20.0)
        reports = probe.named('plan_pick_place')
        assert sum(r.level == DiagnosticStatus.ERROR for r in reports) == 300
        unclear = [r.message for r in reports if r.level == DiagnosticStatus.ERROR and not (
            'is outside the allowed range' in r.message or 'unreachable' in r.message)]
        assert not unclear, unclear[:3]
        assert spin_until(probe.node, lambda: len(probe.trajectories) >= before + 3, 10.0)
        assert len(probe.trajectories) == before + 3  # only the correct requests published
        goals = [(0.3 * math.cos(a), 0.3 * math.sin(a), -0.8) for a in np.linspace(0, 6, 300)]
        futures = [probe.client.call_async(GetPlan.Request(
            start=_pose([0, 0, -0.8, 0, 0, 0, 1]), goal=_pose([*g, 0, 0, 0, 1])))
            for g in goals]
        assert spin_until(probe.node, lambda: all(f.done() for f in futures), 60.0), \
            sum(f.done() for f in futures)
        assert all(len(f.result().plan.poses) == 5 for f in futures)
        # Item 1: a robot file that is not UTF-8, set at runtime, made the planner exit 1.
        broken = tmp_path / 'robot.yaml'
        broken.write_bytes(b'format: bspline_pnp.robot/1\nname: \xff\xfe\n')
        parameters = AsyncParameterClient(probe.node, 'planner_node')
        future = parameters.set_parameters([Parameter('robot', value=str(broken))])
        assert spin_until(probe.node, future.done, 10.0)
        result = future.result().results[0]
        assert not result.successful and str(broken) in result.reason, result.reason
        assert len(probe.call(_pose([*EAC_START, 0, 0, 0, 1]),
                              _pose([*EAC_GOAL, 0, 0, 0, 1])).poses) == 5
        assert planner.poll() is None
    finally:
        probe.close()
        _stopped_cleanly(planner)
    # Item 6: a late subscriber of transient_local gets the last plan, not the last ten.
    planner = start_node('bspline_pnp.ros.planner_node', '-p', 'durability:=transient_local',
                         '-p', 'stamp_policy:=now')
    probe = Probe('reliability_late')
    try:
        probe.ready()
        for x in (0.1, 0.2, 0.3):
            assert len(probe.call(_pose([*EAC_START, 0, 0, 0, 1]),
                                  _pose([x, 0.1, -0.8, 0, 0, 0, 1])).poses) == 5
        late = []
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        probe.node.create_subscription(JointTrajectory, 'joint_trajectory', late.append, qos)
        assert spin_until(probe.node, lambda: late, 10.0)
        spin_until(probe.node, lambda: len(late) > 1, 1.0)  # a replay would come at once
        assert len(late) == 1
        planned = probe.trajectories[-1]
        assert late[0].points[-1].positions == planned.points[-1].positions
    finally:
        probe.close()
        _stopped_cleanly(planner)


def test_an_answer_is_resent_until_the_client_is_matched(monkeypatch):
    # Stress runs: a request sent right after wait_for_service was planned and published but
    # never answered: Fast DDS had not matched the client's response reader within 100 ms
    # and dropped the answer; rclpy only warns. The planner now sends it again.
    import warnings
    from bspline_pnp.ros import answers

    class Logger:
        def __init__(self):
            self.lines = []

        def warning(self, text):
            self.lines.append(('warning', text))

        def error(self, text):
            self.lines.append(('error', text))

    def sender(drops):
        sent = []

        def send(response, header):
            if len(sent) < drops:
                warnings.warn('failed to send response (timeout): client will not receive '
                              'response', RuntimeWarning)
            sent.append((response, header))
        return send, sent

    logger, lost = Logger(), []
    send, sent = sender(2)
    assert answers.send_until_taken(send, 'response', 'header', logger, lambda: lost.append(1))
    assert len(sent) == 3 and lost == []
    assert 'try 3' in logger.lines[-1][1]
    # Never matched: lost after the deadline, counted and logged, not raised.
    monkeypatch.setattr(answers, 'ANSWER_DEADLINE', 0.0)
    send, sent = sender(10)
    assert not answers.send_until_taken(send, 'r', 'h', logger, lambda: lost.append(1))
    assert len(sent) == 1 and lost == [1]
    assert logger.lines[-1][0] == 'error'
    # Other warnings are passed on, not swallowed.
    with pytest.warns(DeprecationWarning):
        answers.send_until_taken(lambda r, h: warnings.warn('old', DeprecationWarning), 'r',
                                 'h', logger, lambda: None)

    # Only Fast DDS drops answers so: with another middleware the service is left alone.
    class Service:
        def send_response(self, response, header):
            pass
    for middleware, wrapped in (('rmw_fastrtps_cpp', True), ('rmw_cyclonedds_cpp', False)):
        monkeypatch.setattr(answers, 'get_rmw_implementation_identifier', lambda: middleware)
        service = Service()
        original = service.send_response
        answers.resend_dropped_answers(service, logger, lambda: None)
        assert (service.send_response != original) == wrapped


@pytest.mark.ros
def test_planner_refuses_mistyped_overrides_and_a_second_server(ros):
    # Item 12: `-p vmax:=3.0` was accepted silently (v_max stayed 10); a second planner on
    # the same service made one request give two trajectories.
    typo = start_node('bspline_pnp.ros.planner_node', '-p', 'vmax:=3.0')
    assert typo.wait(timeout=60) == 1
    _, err = read_output(typo)
    assert 'vmax = 3.0 is invalid' in err and 'did you mean v_max' in err
    assert 'Traceback' not in err
    first = start_node('bspline_pnp.ros.planner_node')
    probe = Probe('reliability_second')
    second = None
    try:
        probe.ready()
        second = start_node('bspline_pnp.ros.planner_node', '-r', '__node:=planner_two')

        def noticed():
            # Refused at start-up when the graph already shows the first planner, or (if
            # discovery was slower than the start-up) an ERROR status of either one.
            return second.poll() is not None or any(
                s.level == DiagnosticStatus.ERROR and 'also served by' in s.message
                for s in probe.reports if s.name.endswith(': status'))
        assert spin_until(probe.node, noticed, 60.0)
        if second.poll() is not None:
            _, err = read_output(second)
            assert second.returncode == 1, err
            # named as far as the graph knows it at that moment
            assert '/plan_pick_place' in err and 'served by' in err, err
        else:
            message = next(s.message for s in probe.reports if s.name.endswith(': status')
                           and 'also served by' in s.message)
            # the other server by name, or, while the graph has not named it yet, said so
            assert any(name in message for name in (
                '/planner_node', '/planner_two', 'a node the graph does not name yet'))
        assert len(probe.call(_pose([*EAC_START, 0, 0, 0, 1]),
                              _pose([*EAC_GOAL, 0, 0, 0, 1])).poses) == 5
    finally:
        probe.close()
        if second is not None:
            stop_node(second)
        _stopped_cleanly(first)


def _trajectory(names, points, times):
    message = JointTrajectory(joint_names=list(names))
    for positions, t in zip(points, times):
        sec = int(math.floor(t)) if math.isfinite(t) else 0
        nanosec = int(round((t - sec) * 1e9)) if math.isfinite(t) else 0
        message.points.append(JointTrajectoryPoint(
            positions=[float(v) for v in positions],
            time_from_start=Duration(sec=sec, nanosec=min(max(nanosec, 0), 999_999_999))))
    return message


def _malformed_trajectory(rng, names, home):
    """One JointTrajectory the simulator must reject."""
    count = int(rng.integers(2, 6))
    points = np.tile(home, (count, 1)) + rng.normal(scale=1e-3, size=(count, len(home)))
    points[0] = home
    times = list(np.arange(1, count + 1) * 0.1)
    names = list(names)
    kind = int(rng.integers(7))
    if kind == 0:  # an unknown or missing joint
        names[int(rng.integers(len(names)))] = 'elbow'
    elif kind == 1:  # a point array of the wrong length
        message = _trajectory(names, points, times)
        message.points[int(rng.integers(count))].positions = [0.1] * int(rng.integers(0, 3))
        return message
    elif kind == 2:  # non-finite positions
        points[int(rng.integers(1, count)), int(rng.integers(len(home)))] = float(
            rng.choice([math.nan, math.inf]))
    elif kind == 3:  # times that do not increase
        times[int(rng.integers(1, count))] = times[0]
    elif kind == 4:  # beyond the position limits
        points[1:, 0] = float(rng.choice([3.5, -3.5, 10.0]))
    elif kind == 5:  # far from the simulated state (from time 0: not reached by a quintic)
        points[:, 1] += 0.5
        times = list(np.arange(count) * 0.1)
    else:  # longer than max_duration
        times[-1] = float(rng.uniform(61.0, 10_000.0))
    return _trajectory(names, points, times)


def _rejected(probe):
    return [s for s in probe.reports if is_report(s, SIMULATOR_DIAGNOSTIC)
            and s.level == DiagnosticStatus.ERROR]


def _moves(probe):
    return [s for s in probe.reports if is_report(s, SIMULATOR_DIAGNOSTIC)
            and s.level != DiagnosticStatus.ERROR]


@pytest.mark.ros
def test_simulator_fuzz_and_runtime_parameters(ros, tmp_path):
    # 100 malformed trajectories (seeded) each get an ERROR report and change nothing;
    # item 10: runtime parameters apply at once (start_tolerance) or are refused (dt).
    config = tmp_path / 'simulator.yaml'
    config.write_text('simulator_node:\n  ros__parameters:\n    residual_window: 0.2\n'
                      '    real_time_factor: 0.0\n')
    simulator = start_node('bspline_pnp.ros.simulator_node', '-p', f'config_file:={config}')
    probe = Probe('reliability_simulator')
    states = []
    probe.node.create_subscription(JointState, 'joint_states', states.append, RELIABLE)
    publisher = probe.node.create_publisher(JointTrajectory, 'joint_trajectory', RELIABLE)
    parameters = AsyncParameterClient(probe.node, 'simulator_node')
    robot = load_robot('delta')
    try:
        assert spin_until(probe.node, lambda: states and publisher.get_subscription_count(),
                          60.0)
        home = np.array(states[-1].position)
        rng = np.random.default_rng(7)
        for _ in range(100):
            publisher.publish(_malformed_trajectory(rng, robot.joint_names, home))
        assert spin_until(probe.node, lambda: len(_rejected(probe)) >= 100, 30.0)
        rejected = _rejected(probe)
        assert len(rejected) == 100
        assert all('trajectory rejected' in r.message for r in rejected)
        states.clear()
        spin_until(probe.node, lambda: len(states) > 10, 10.0)
        assert np.all(np.isfinite([s.position for s in states]))
        np.testing.assert_allclose(states[-1].position, home, atol=1e-3)
        # a correct trajectory still executes: the move report comes
        away = home + [0.05, 0.0, 0.0, 0.0]
        publisher.publish(_trajectory(robot.joint_names, [states[-1].position, away],
                                      [0.0, 0.5]))
        assert spin_until(probe.node, lambda: _moves(probe), 30.0), \
            [r.message for r in probe.reports[-3:]]
        far = np.array(states[-1].position) + [0.2, 0.0, 0.0, 0.0]
        future = parameters.set_parameters([Parameter('start_tolerance', value=5.0)])
        assert spin_until(probe.node, future.done, 10.0)
        assert future.result().results[0].successful
        count = len(_moves(probe))
        publisher.publish(_trajectory(robot.joint_names, [far, far], [0.0, 0.2]))
        assert spin_until(probe.node, lambda: len(_moves(probe)) > count, 30.0)
        assert len(_rejected(probe)) == 100  # no rejection this time
        future = parameters.set_parameters([Parameter('dt', value=0.0005),
                                            Parameter('kp', value=[1.0, 2.0])])
        assert spin_until(probe.node, future.done, 10.0)
        results = future.result().results
        assert not results[0].successful and 'read-only' in results[0].reason
        assert not results[1].successful and 'one per joint' in results[1].reason
    finally:
        probe.close()
        _stopped_cleanly(simulator)


def _limit_file_size(limit):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() fails with EFBIG instead
    return apply


@pytest.mark.ros
def test_a_full_disk_stops_the_recording_not_the_recorder(ros, tmp_path):
    # Item 4: the recorder crashed when its disk filled (and bring-up then stopped the
    # planner and the simulator). A file-size limit stands in for the full disk.
    bag = tmp_path / 'bag'
    command = [sys.executable, '-m', 'bspline_pnp.ros.recorder_node', '--out', str(bag),
               '--topics', '/joint_states']
    recorder = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True,
                                preexec_fn=_limit_file_size(200_000))
    probe = Probe('reliability_recorder')
    publisher = probe.node.create_publisher(JointState, '/joint_states', RELIABLE)
    try:
        assert spin_until(probe.node, lambda: publisher.get_subscription_count() >= 1, 60.0)
        names = [f'joint_{k}' for k in range(50)]
        sent = 0

        def failed():
            return any(s.level == DiagnosticStatus.ERROR
                       for s in probe.named('recorder_node: status'))
        # About 75 kB/s: several chunks reach the disk (every 0.5 s) before the limit.
        while not failed() and sent < 2000:
            publisher.publish(JointState(name=names, position=[float(sent)] * 50))
            sent += 1
            spin_until(probe.node, lambda: False, 0.02)
        assert spin_until(probe.node, failed, 10.0), sent
        error = [s for s in probe.named('recorder_node: status')
                 if s.level == DiagnosticStatus.ERROR][-1]
        assert 'recording stopped' in error.message and 'File too large' in error.message
        assert recorder.poll() is None  # still up, still reporting
    finally:
        probe.close()
        recorder.send_signal(signal.SIGINT)
        out, err = recorder.communicate(timeout=30)
    assert recorder.returncode == 1 and 'stopped early' in err and 'Traceback' not in err
    with open(next(bag.glob('*.mcap')), 'rb') as stream:  # the chunks before are readable
        readable = 0
        try:
            for record in StreamReader(stream).records:
                readable += isinstance(record, Message)
        except EndOfFile:  # the record cut by the limit ends the file
            pass
    assert readable > 10, readable
    # Campaign 2, item 14: the final count said "wrote 5" with 4 readable; it counts what
    # reached the disk now, and what a refused chunk held as not written.
    wrote = int(out.split('recorder_node: wrote ', 1)[1].split(' ', 1)[0])
    assert wrote == readable, out
    assert 'received but not written: ' in out


@pytest.mark.ros
def test_second_campaign_a_large_trajectory_does_not_stop_joint_states(ros):
    # Campaign 2, item 3: max_duration could be raised to 3600 s (a 1000 s trajectory then
    # took the RSS from 328 to 1902 MB and stopped joint_states for 5 s); a 100,001-point
    # trajectory stopped them for 3.5 s. Trajectories are now taken in on a thread of
    # their own, and max_duration is at most 60 s.
    simulator = start_node('bspline_pnp.ros.simulator_node')
    probe = Probe('reliability_large', trajectories=False)
    arrivals = []
    probe.node.create_subscription(JointState, 'joint_states',
                                   lambda m: arrivals.append(time.monotonic()), RELIABLE)
    publisher = probe.node.create_publisher(JointTrajectory, 'joint_trajectory', RELIABLE)
    parameters = AsyncParameterClient(probe.node, 'simulator_node')
    robot = load_robot('delta')
    try:
        assert spin_until(probe.node, lambda: arrivals and publisher.get_subscription_count(),
                          60.0)
        future = parameters.set_parameters([Parameter('max_duration', value=3600.0)])
        assert spin_until(probe.node, future.done, 10.0)
        assert not future.result().results[0].successful
        home = [float(v) for v in robot.home]
        for count, duration in ((100_001, 50.0), (60_000, 59.0)):
            message = JointTrajectory(joint_names=list(robot.joint_names))
            nanoseconds = np.round(np.linspace(0.0, duration, count) * 1e9).astype(np.int64)
            message.points = [JointTrajectoryPoint(positions=home, time_from_start=Duration(
                sec=int(ns // 10**9), nanosec=int(ns % 10**9))) for ns in nanoseconds]
            before = len(_rejected(probe))
            began = len(arrivals)
            publisher.publish(message)
            # the stimulus: watch joint_states for 3 s while it is taken in
            spin_until(probe.node, lambda: False, 3.0)
            gaps = np.diff(arrivals[began:])
            assert len(gaps) > 50 and gaps.max() < 1.0, (count, gaps.max())
            if count > 100_000:
                assert spin_until(probe.node, lambda: len(_rejected(probe)) > before, 10.0)
                assert 'max_points' in _rejected(probe)[-1].message
        # the 59 s move is taken in and executes (however long the take-in took here)
        assert spin_until(probe.node, lambda: any(
            'executing' in s.message for s in probe.named('simulator_node: status')), 30.0)
    finally:
        probe.close()
        _stopped_cleanly(simulator)


def _recorder(bag, *topics):
    return start_process([sys.executable, '-m', 'bspline_pnp.ros.recorder_node', '--out',
                          str(bag), '--topics', *topics])


def _readable_messages(bag):
    from bspline_pnp.ros.bag import read_messages
    return read_messages(str(bag))


@pytest.mark.ros
def test_second_campaign_a_burst_reaches_the_disk_without_a_later_message(ros, tmp_path):
    # Campaign 2, item 12: chunks were flushed only when a message was written, so a
    # SIGKILL 3.4 s after a burst of 6 plans kept 1 of them.
    bag = tmp_path / 'bag'
    recorder = _recorder(bag, '/joint_trajectory')
    probe = Probe('reliability_burst', trajectories=False)
    publisher = probe.node.create_publisher(JointTrajectory, '/joint_trajectory', RELIABLE)
    try:
        assert spin_until(probe.node, lambda: publisher.get_subscription_count() >= 1, 60.0)
        time.sleep(1.0)  # the stimulus: the burst comes well after the last flush
        for k in range(6):
            publisher.publish(JointTrajectory(joint_names=[f'burst_{k}']))
        # Three chunk periods (0.5 s) with no further message, then a kill.
        spin_until(probe.node, lambda: False, 1.5)
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=30)
    finally:
        probe.close()
        stop_node(recorder)
    contents = _readable_messages(bag)
    assert len(contents.messages) == 6 and 'metadata.yaml' in contents.note


@pytest.mark.ros
def test_second_campaign_an_unrecordable_topic_is_skipped_and_named(ros, tmp_path):
    # Campaign 2, item 11: one topic of a type the bag cannot hold (nav_msgs/msg/Goals)
    # stopped the whole recording ("395 messages dropped since").
    from nav_msgs.msg import Goals
    bag = tmp_path / 'bag'
    recorder = _recorder(bag, '/joint_states', '/goals')
    probe = Probe('reliability_goals', trajectories=False)
    states = probe.node.create_publisher(JointState, '/joint_states', RELIABLE)
    goals = probe.node.create_publisher(Goals, '/goals', RELIABLE)
    try:
        assert spin_until(probe.node, lambda: states.get_subscription_count() >= 1, 60.0)

        def skipped():
            return any('not recordable: /goals' in s.message and s.level == DiagnosticStatus.WARN
                       for s in probe.named('recorder_node: status'))
        sent = 0
        while not skipped() and sent < 400:  # the recorder finds /goals in the graph
            goals.publish(Goals())
            states.publish(JointState(name=['a'], position=[float(sent)]))
            sent += 1
            spin_until(probe.node, lambda: False, 0.01)
        assert skipped(), sent
        for k in range(100):  # recorded after the skip too
            states.publish(JointState(name=['after'], position=[float(k)]))
            spin_until(probe.node, lambda: False, 0.005)
        spin_until(probe.node, lambda: False, 0.5)
    finally:
        probe.close()
        code, out, err = stop_node(recorder, timeout=30)
    assert code == 0, err
    assert '/goals was not recorded: nav_msgs/msg/Goals' in err and 'Traceback' not in err
    contents = _readable_messages(bag)
    recorded = [deserialize_message(m[3], JointState) for m in contents.messages
                if m[0] == '/joint_states']
    assert len(recorded) == sent + 100 and recorded[-1].name == ['after']
    assert set(contents.topics) == {'/joint_states'}


@pytest.mark.ros
def test_second_campaign_our_tools_read_a_killed_recording(ros, tmp_path):
    # Campaign 2, item 13: identify and plot needed metadata.yaml (absent after SIGKILL)
    # and gave tracebacks with exit 1 on truncated bags.
    from bspline_pnp.tools.figures import bag_figures
    whole = tmp_path / 'whole'
    assert run_cli('simulate', '--bag', str(whole), '--accel-noise', '0.1').returncode == 0
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = next(whole.glob('*.mcap')).read_bytes()
    # no metadata.yaml, and the file cut inside its summary (as a kill leaves it)
    (cut / 'cut_0.mcap').write_bytes(data[:int(len(data) * 0.9)])
    contents = _readable_messages(cut)
    assert contents.messages and 'cut record' in contents.note
    run = run_cli('identify', str(cut), '--json')
    assert run.returncode in (0, 1) and 'Traceback' not in run.stderr, run.stderr
    assert 'metadata.yaml' in run.stderr and 'cut record' in run.stderr
    paths = bag_figures(str(cut), str(tmp_path / 'figures'))
    assert paths
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'x_0.mcap').write_bytes(data[:40])  # nothing readable: one line, exit 2
    plot = ('plot', str(empty), '--out', str(tmp_path / 'f2'))
    for command in (('identify', str(empty)), plot):
        run = run_cli(*command)
        assert run.returncode == 2 and run.stderr.count('\n') == 1, run.stderr
        assert 'a bag with a readable message' in run.stderr


def _catches(pid, signum):
    """Whether the process has a handler for signum (its SigCgt mask in /proc)."""
    with open(f'/proc/{pid}/status') as status:
        mask = next(int(line.split()[1], 16) for line in status if line.startswith('SigCgt:'))
    return bool(mask >> (signum - 1) & 1)


def _bringup(*args):
    return start_process([sys.executable, '-m', 'bspline_pnp.tools.cli', 'bringup', *args])


@pytest.mark.ros
def test_with_record_no_plan_is_missing_from_the_bag(ros, tmp_path):
    # Item 9: a request sent as soon as the service answered could reach joint_trajectory
    # before the recorder had subscribed. And one SIGINT stops the cell (every node at
    # once, as ros2 launch does) with no escalation, the bag holding every plan.
    bag = tmp_path / 'bag'
    planner = tmp_path / 'planner.yaml'  # plans from the given starts, wherever the robot is
    planner.write_text('planner_node:\n  ros__parameters:\n    state_tolerance: 0.0\n')
    cell = _bringup('--record', str(bag), '--planner-config', str(planner))
    # Not subscribed to the trajectory itself: the planner waits for two subscribers, the
    # simulator and the recorder, and this test must not be taken for one of them.
    probe = Probe('reliability_bag', trajectories=False)
    goals = (0.3, -0.25, 0.35)
    try:
        assert probe.client.wait_for_service(timeout_sec=60.0)
        # At once, no wait for anything else; from given starts, so that each plans
        # whether or not a joint state has arrived.
        robot = load_robot('delta')
        home = robot.forward_kinematics(robot.home[None])[0][0]
        plans = [probe.call(_pose([*home, 0, 0, 0, 1]), _pose([x, 0.1, -0.8, 0, 0, 0, 1]),
                            30.0) for x in goals]
        assert [len(p.poses) for p in plans] == [5, 5, 5]
        assert spin_until(probe.node, lambda: len(probe.named('plan_pick_place')) >= 3, 10.0)
        assert spin_until(probe.node, lambda: any(  # a move executed
            'move done' in s.message for s in probe.named(SIMULATOR_DIAGNOSTIC)), 30.0), [
            (s.name, s.message) for s in probe.reports if 'status' not in s.name]
    finally:
        probe.close()
        began = time.monotonic()
        out, _ = _stopped_cleanly(cell)
    print(f'bring-up with a recording stopped in {time.monotonic() - began:.2f} s')
    assert 'did not stop' not in out, out  # nobody needed SIGTERM
    counts = bag_messages(bag)
    recorded = [deserialize_message(d, JointTrajectory) for d in counts['/joint_trajectory']]
    assert len(recorded) == 3  # every trajectory, each the plan that was answered
    for trajectory, x in zip(recorded, goals):
        goal, _ = robot.forward_kinematics(np.array(trajectory.points[-1].positions)[None])
        assert goal[0][:3] == pytest.approx([x, 0.1, -0.8], abs=1e-9)
    assert len(counts.get('/planned_path', [])) == 3
    # the planner's three reports are in the bag as well
    reports = [s for data in counts['/diagnostics']
               for s in deserialize_message(data, DiagnosticArray).status
               if s.name.endswith('plan_pick_place')]
    assert len(reports) == 3


@pytest.mark.ros
def test_a_recorder_that_fails_does_not_stop_the_cell(ros, tmp_path):
    # Item 4: bring-up stopped the planner and the simulator when the recorder died.
    blocker = tmp_path / 'file'
    blocker.write_text('not a folder')
    planner = tmp_path / 'planner.yaml'
    planner.write_text('planner_node:\n  ros__parameters:\n    subscriber_timeout: 1.0\n')
    cell = _bringup('--record', str(blocker / 'bag'), '--planner-config', str(planner))
    probe = Probe('reliability_no_bag')
    try:
        probe.ready()
        # Planned from the robot's state: the planner's own status must have it.
        assert spin_until(probe.node, lambda: planner_has_state(probe.reports), 30.0)
        plan = probe.call(_pose([*EAC_START, 0, 0, 0, 0]), _pose([*EAC_GOAL, 0, 0, 0, 1]))
        assert len(plan.poses) == 5, [r.message for r in probe.named('plan_pick_place')]
        # The recorder fails as it starts, which on a busy machine can come after the
        # planner served: the cell is stopped only once bring-up has seen it fail.
        assert spin_until(probe.node, lambda: 'recorder_node exited with status 1'
                          in read_output(cell)[0], 60.0)
        assert cell.poll() is None
    finally:
        probe.close()
        code, out, err = stop_node(cell, timeout=30)
    assert 'recorder_node exited with status 1' in out and 'keep running' in out
    assert 'recorder_node: could not start' in err and 'Traceback' not in err
    assert code == 1  # the recorder did not stop cleanly: bring-up says so


@pytest.mark.ros
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
@pytest.mark.parametrize('delay', [0.2, 0.6, 1.2])
def test_second_campaign_bringup_signalled_while_it_starts_stops_cleanly(ros, signum, delay):
    # Campaign 2, item 9: a signal in bring-up's first 1.5 s (while the command line
    # imported the planner to build its parser) gave a traceback and exit -2 or -15.
    # Bring-up notes the signals from its first line on; before that (the interpreter
    # starting: 0.08 s here, more than 0.2 s on a busy machine) a SIGTERM ends any process.
    # So the delay counts from the moment the process catches SIGTERM.
    cell = _bringup()
    deadline = time.monotonic() + 60
    while not _catches(cell.pid, signal.SIGTERM):
        assert cell.poll() is None and time.monotonic() < deadline
        time.sleep(0.005)
    time.sleep(delay)  # the stimulus: a signal at a chosen moment of the start-up
    cell.send_signal(signum)
    code = cell.wait(timeout=60)
    out, err = read_output(cell)
    assert code == 0, out + err
    assert 'Traceback' not in err, err
    pids = [int(line.rsplit('pid ', 1)[1].rstrip(')')) for line in out.splitlines()
            if 'started' in line and '(pid ' in line]
    for pid in pids:  # whatever it had started is gone
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.ros
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_a_node_stopped_while_it_imports_exits_at_once(ros, signum):
    # Fresh-clone CI: bring-up stopped while its nodes imported their modules (four or
    # five seconds on a loaded machine) escalated to SIGTERM after 5 s. The stop signals
    # were blocked through the imports, so the stop waited for them and for the node's
    # construction. Started as bring-up starts it (the signals blocked) and signalled at
    # once, the node now ends before any of its modules is imported: nothing to take down.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        node = start_process([sys.executable, '-m', 'bspline_pnp.ros.entry', 'planner_node'])
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    node.send_signal(signum)  # pending in the child until its entry point unblocks it
    code = node.wait(timeout=60)
    out, err = read_output(node)
    assert code == 0, out + err
    assert err == f'planner_node: stopped by {signal.Signals(signum).name} while starting\n'
    assert out == ''


@pytest.mark.ros
@pytest.mark.parametrize('sequence', [
    (signal.SIGTERM, signal.SIGINT), (signal.SIGTERM, signal.SIGTERM),
    (signal.SIGINT, signal.SIGINT, signal.SIGTERM)], ids=['term-int', 'term-term', 'int-int-term'])
def test_bringup_stops_every_child_for_any_signal_sequence(ros, sequence):
    # Item 7: SIGTERM then SIGINT 100 ms apart made bring-up exit 130 with a traceback; two
    # SIGTERMs made it exit while its children still ran.
    cell = _bringup()
    probe = Probe('reliability_signals')
    try:
        probe.ready()
    finally:
        probe.close()
    for k, signum in enumerate(sequence):
        if k:
            time.sleep(0.1)  # the stimulus: signals 100 ms apart, as in the campaign
        cell.send_signal(signum)
    code = cell.wait(timeout=60)
    out, err = read_output(cell)
    pids = [int(line.rsplit('pid ', 1)[1].rstrip(')')) for line in out.splitlines()
            if 'started' in line and '(pid ' in line]
    assert len(pids) == 2
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    assert code == 0, out + err
    assert 'Traceback' not in err


def test_a_stop_that_hangs_ends_the_node_with_its_stacks_and_status_1():
    # A simulator once hung in the middleware's clean-up after SIGINT, until bring-up
    # killed it. A stop that hangs now ends after STOP_DEADLINE with every thread's stack on
    # stderr and a non-zero status (a hang is a bad stop, and a supervisor must see it).
    code = ('import time\nfrom bspline_pnp.ros import node_parameters as n\n'
            'class Hanging(n.Node):\n'
            '    def on_stop(self, executor):\n'
            '        time.sleep(30)\n'
            'n.STOP_DEADLINE = 0.5\n'
            'import os, signal, threading\n'
            'threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()\n'
            'n.run_node(lambda: Hanging("probe_node"), "probe_node")\n')
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 1, run.stderr
    assert 'Timeout' in run.stderr and 'on_stop' in run.stderr  # where it hung


@pytest.mark.ros
@pytest.mark.parametrize('delay', [0.002, 0.006])
def test_a_stop_signal_during_a_request_publishes_its_trajectory(ros, delay):
    # Campaign 2, item 6: SIGINT 0-12 ms after a request: the client got its plan, but the
    # trajectory was never published (7 of 9 trials: the stop came between the answer and
    # the publish). Answered means published: the stop publishes what was answered.
    planner = start_node('bspline_pnp.ros.planner_node', '-p', 'state_tolerance:=0.0')
    probe = Probe('reliability_stop_request')
    try:
        probe.ready()
        robot = load_robot('delta')
        home = robot.forward_kinematics(robot.home[None])[0][0]
        future = probe.client.call_async(GetPlan.Request(
            start=_pose([*home, 0, 0, 0, 1]), goal=_pose([*EAC_GOAL, 0, 0, 0, 1])))
        began = time.monotonic()
        while time.monotonic() < began + delay:  # the stimulus: the stop while it plans
            pass
        planner.send_signal(signal.SIGINT)
        # Bounds, not waits: the planner is gone by then, so an answer has arrived or never
        # will; an answer must bring its trajectory.
        assert spin_until(probe.node, lambda: planner.poll() is not None, 20.0)
        if spin_until(probe.node, future.done, 2.0):
            assert len(future.result().plan.poses) == 5
            assert spin_until(probe.node, lambda: probe.trajectories, 10.0)
        code, _, err = stop_node(planner)
        assert code == 0 and 'Traceback' not in err, err
    finally:
        probe.close()
        stop_node(planner)
