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

"""The closed-loop simulator: tracking, torques, faults, the compliance mode, batch mode."""

import dataclasses
import json
import math

from bspline_pnp.common.errors import ConfigurationError, InvalidRequestError
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.plan import plan_for_robot
from bspline_pnp.simulation.closed_loop import Compliance, Reference, Session, \
    SimulationSettings, Simulator, summarize, TrajectoryRejected
from bspline_pnp.simulation.settings import build_config, load_values
from helpers import run_cli
import numpy as np
import pytest


@pytest.fixture(scope='module')
def config():
    return build_config(load_values(), 'test')


@pytest.fixture(scope='module')
def eac(config):
    robot = config.robot
    move = robot.reference_move
    result = plan_for_robot(robot, move['start'], move['goal'], move['height'],
                            CartesianLimits(10.0, 120.0))
    return Reference.from_samples(result.joints)


def test_closed_loop_tracks_and_its_torques_match_the_feed_forward(config, eac):
    simulator = Simulator(config.robot, config.simulation, eac.position[0])
    record = simulator.execute(eac)
    summary = summarize(record, config.robot.joint_names, config.simulation)
    assert summary['saturated_steps'] == 0
    assert summary['tracking_error_max'] < 1e-3  # rad, stated in the README
    peak = max(summary['peak_torque'].values())
    assert summary['feed_forward_error_max'] < 0.03 * peak  # PD adds under 3 % of the peak
    assert np.max(np.abs(record.position[-1] - eac.position[-1])) < 1e-4  # it settles there


def test_pinocchio_backend_agrees_with_the_compiled_one(config, eac):
    settings = SimulationSettings(**{**vars(config.simulation), 'backend': 'pinocchio'})
    short = Reference(eac.names, eac.t[:40], eac.position[:40], eac.velocity[:40],
                      eac.acceleration[:40], eac.effort[:40])
    compiled = Simulator(config.robot, config.simulation, short.position[0]).execute(
        short, window=0.0)
    reference = Simulator(config.robot, settings, short.position[0]).execute(short, window=0.0)
    assert np.max(np.abs(compiled.position - reference.position)) < 1e-10
    assert np.max(np.abs(compiled.tool_acceleration - reference.tool_acceleration)) < 1e-8


def test_scara_runs_through_pinocchio(tmp_path):
    robot = load_robot('scara')
    config = build_config({**load_values(), 'robot': 'scara', 'kp': [400.0, 200.0, 4000.0, 2.0],
                           'kd': [30.0, 10.0, 150.0, 0.1]}, 'test', robot)
    move = robot.reference_move
    result = plan_for_robot(robot, move['start'], move['goal'], move['height'],
                            CartesianLimits(3.0, 30.0))
    reference = Reference.from_samples(result.joints)
    record = Simulator(robot, config.simulation, reference.position[0]).execute(reference, 0.1)
    summary = summarize(record, robot.joint_names, config.simulation)
    assert summary['tracking_error_max'] < 1e-3


def test_compliance_mode_matches_its_analytic_step_response():
    mode = Compliance(20.0, 30.0, 0.05, 0.1)
    dt = 1e-3
    steps = np.zeros((400, 2))
    steps[:, :] = 1.0  # a unit step of tool-point acceleration
    response, _ = mode.respond(steps, dt)
    t = dt * np.arange(1, 401)
    for axis, (f, z) in enumerate(((20.0, 0.05), (30.0, 0.1))):
        w = 2 * math.pi * f
        wd = w * math.sqrt(1 - z * z)
        # x'' + 2 z w x' + w^2 x = -1 from rest; end-effector acceleration = 1 + x''.
        x = -(1 - np.exp(-z * w * t) * (np.cos(wd * t) + z * w / wd * np.sin(wd * t))) / w**2
        xd = -np.exp(-z * w * t) * np.sin(wd * t) * (w ** 2 / wd) / w ** 2
        expected = -(2 * z * w * xd + w * w * x)
        assert np.max(np.abs(response[:, axis] - expected)) < 1e-9


def test_bad_trajectories_are_rejected_and_change_nothing(config, eac):
    session = Session(config.robot, config.simulation, eac.position[0])
    session.advance(5)
    before = session.simulator.q.copy()
    names = list(eac.names)
    cases = [
        Reference(tuple(names[:3]), eac.t, eac.position[:, :3], eac.velocity[:, :3],
                  eac.acceleration[:, :3], None),
        Reference(tuple(names[:3] + ['wrist']), eac.t, eac.position, eac.velocity,
                  eac.acceleration, None),
        Reference(eac.names, eac.t, np.where(np.arange(4) == 1, np.nan, eac.position),
                  eac.velocity, eac.acceleration, None),
        Reference(eac.names, eac.t[::-1].copy(), eac.position, eac.velocity, eac.acceleration,
                  None),
        Reference(eac.names, eac.t, eac.position + 0.2, eac.velocity, eac.acceleration, None),
    ]
    for reference in cases:
        with pytest.raises(TrajectoryRejected):
            session.submit(reference)
        assert not session.executing
    session.advance(5)
    assert np.max(np.abs(session.simulator.q - before)) < 1e-6  # still holding


def test_a_new_trajectory_preempts_the_current_one(config, eac):
    session = Session(config.robot, config.simulation, eac.position[0])
    session.submit(eac)
    chunk = session.advance(50)
    here = chunk.position[-1]
    back = Reference(eac.names, np.array([0.0, 0.3]), np.stack([here, eac.position[0]]),
                     np.zeros((2, 4)), np.zeros((2, 4)), None)
    session.submit(back)
    summaries = []
    while session.executing:
        summaries += session.advance(100).summaries
    assert len(summaries) == 1 and summaries[0]['T'] == pytest.approx(0.3)
    assert np.max(np.abs(session.simulator.q - eac.position[0])) < 1e-3


def test_torque_saturation_is_counted(config):
    robot = config.robot
    move = robot.reference_move
    result = plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS,
                            policy='paper', T=0.2, enforce_limits=False)
    reference = Reference.from_samples(result.joints)
    # a study beyond the torque limits (the node refuses such efforts at receipt)
    record = Simulator(robot, config.simulation, reference.position[0]).execute(
        reference, 0.1, limits=False)
    summary = summarize(record, robot.joint_names, config.simulation)
    assert summary['saturated_steps'] > 0
    assert summary['peak_torque']['arm_1'] == pytest.approx(100.0)


def test_simulate_command_gives_the_documented_keys():
    out = run_cli('simulate', '--trajectory', 'lame', '--T', '0.25', '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) >= {'peak_torque', 'residual_u', 'residual_v', 'tracking_error_max'}
    assert set(data['peak_torque']) == {'arm_1', 'arm_2', 'arm_3', 'tool_rotation'}
    assert data['T'] == 0.25 and data['method'] == 'lame'
    bad = run_cli('simulate', '--T', '-1')
    assert bad.returncode == 2 and 'T = ' in bad.stderr


def test_servo_period_must_divide_the_control_step_and_is_read_only(config):
    assert config.simulation.substeps == 4  # the 4 kHz drive loop of simulator.yaml
    settings = SimulationSettings(**{**vars(config.simulation), 'servo_period': 0.0003})
    with pytest.raises(InvalidRequestError, match='servo_period = 0.0003'):
        Simulator(config.robot, settings)
    with pytest.raises(ConfigurationError, match='servo_period'):
        build_config({**load_values(), 'servo_period': 0.0003}, 'test')
    session = Session(config.robot, config.simulation, config.robot.home)
    with pytest.raises(InvalidRequestError, match='read-only'):
        session.update(SimulationSettings(**{**vars(config.simulation),
                                             'servo_period': 0.0005}))


def test_a_session_executes_a_move_as_the_batch_mode_does(config, eac):
    # Chunks of control steps (the node's timer) and one batch give the same servo steps.
    batch = Simulator(config.robot, config.simulation, eac.position[0]).execute(eac)
    session = Session(config.robot, config.simulation, eac.position[0])
    session.submit(eac)
    summaries, positions = [], []
    while not summaries:
        chunk = session.advance(7)
        summaries += chunk.summaries
        positions.append(chunk.position)
    positions = np.concatenate(positions)[:len(batch.t)]
    np.testing.assert_allclose(positions, batch.position, rtol=0, atol=1e-12)
    expected = summarize(batch, config.robot.joint_names, config.simulation)
    assert summaries[0]['residual_u'] == pytest.approx(expected['residual_u'], rel=1e-9)
    assert summaries[0]['settle_time'] == expected['settle_time']


def test_a_loop_closed_at_the_control_rate_leaks_more_vibration(config):
    # The drive's torque held over its step is what the shaped plan cannot cancel: with
    # the loop at 1 kHz the ZVD-shaped EAC leaves several times the residual of 4 kHz.
    robot = config.robot
    move = robot.reference_move
    result = plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS,
                            shaping='zvd')
    reference = Reference.from_samples(result.joints)
    residual = {}
    for servo in (0.001, 0.00025):
        settings = SimulationSettings(**{**vars(config.simulation), 'servo_period': servo})
        record = Simulator(robot, settings, reference.position[0]).execute(reference)
        summary = summarize(record, robot.joint_names, settings)
        residual[servo] = max(summary['residual_u'], summary['residual_v'])
    assert residual[0.00025] < 0.5 * residual[0.001]


def test_settle_time_is_never_before_the_move_ends(config, eac):
    record = Simulator(config.robot, config.simulation, eac.position[0]).execute(eac)
    still = dataclasses.replace(record, end_effector=np.zeros_like(record.end_effector))
    assert summarize(still, config.robot.joint_names, config.simulation)['settle_time'] == \
        pytest.approx(record.duration)


def test_a_continuation_taken_in_late_carries_on_seamlessly(config, eac):
    # Moves back to back: the planner publishes the rest of the executing trajectory (then
    # more); timed from its arrival, it replaces the one under way without a seam, even
    # when the simulator takes it in a few steps after it arrived.
    from bspline_pnp.ros.schedule import Schedule, Segment
    plain = Session(config.robot, config.simulation, eac.position[0])
    plain.submit(eac)
    reference = plain.advance(300).position
    spliced = Session(config.robot, config.simulation, eac.position[0])
    spliced.submit(eac)
    before = spliced.advance(100).position
    schedule = Schedule()
    schedule.restart(0, Segment(1, 0.0, eac.t, eac.position, eac.velocity, eac.acceleration,
                                eac.effort))
    points = schedule.points_from(int(0.095 * 1e9))  # published 5 steps ago
    rest = Reference(eac.names, points.t, points.position, points.velocity,
                     points.acceleration, points.effort)
    spliced.start(spliced.prepare(rest, arrival=spliced.time - 0.005))
    after = spliced.advance(200).position
    assert np.max(np.abs(np.vstack([before, after]) - reference)) < 1e-9


def test_a_trajectory_whose_first_point_comes_later_is_reached_from_the_state(config):
    # As the controller interpolates from its state before the first point.
    robot = config.robot
    session = Session(robot, config.simulation, config.home)
    goal = np.asarray(config.home) + [0.05, -0.05, 0.05, 0.0]  # beyond start_tolerance
    zero = np.zeros((2, 4))
    session.submit(Reference(tuple(robot.joint_names), np.array([0.2, 0.3]),
                             np.stack([goal, goal]), zero, zero, None))
    chunk = session.advance(600)
    assert np.max(np.abs(chunk.position[-1] - goal)) < 1e-3
    assert np.max(np.abs(np.diff(chunk.position, axis=0))) < 0.002  # no step: a quintic
