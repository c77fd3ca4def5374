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

"""The robot plan facade: timing policies, joint-limit T, limit checks, configuration errors."""


from bspline_pnp.common.errors import BsplinePnpError, ConfigurationError, InvalidRequestError, \
    JointLimitError, SingularityError, UnreachableError
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.model import cartesian_trajectory, check_limits
from bspline_pnp.robots.plan import plan_for_robot, TORQUE_HEADROOM
from helpers import compiled_again
from hypothesis import assume, given, HealthCheck, settings, strategies as st
import numpy as np
import pytest


@pytest.fixture(scope='module')
def delta():
    return load_robot('delta')


def _eac(robot, **options):
    move = robot.reference_move
    return plan_for_robot(robot, move['start'], move['goal'], move['height'], **options)


def test_eac_on_the_delta_is_set_by_the_arm_torque(delta):
    both = _eac(delta, limits=PAPER_LIMITS)
    paper_T = both.cartesian.timing.bounds['acceleration']
    assert paper_T == pytest.approx(0.198, rel=0.01)  # Eq. 26 with the paper's limits
    assert both.binding_limit == 'arm_1.torque'
    assert both.T > paper_T
    peak = both.joints.peaks()['arm_1']['torque']
    top = 100.0 * (1.0 - TORQUE_HEADROOM)  # the default keeps headroom for the feedback
    assert peak <= top and peak > top - 1.0  # the binding limit is reached, not exceeded
    joint_only = _eac(delta, policy='joint')
    assert joint_only.T == pytest.approx(both.T, rel=1e-9)
    assert 'velocity' not in joint_only.cartesian.timing.bounds


def test_paper_policy_checks_every_joint_sample(delta):
    with pytest.raises(JointLimitError) as error:
        _eac(delta, limits=PAPER_LIMITS, policy='paper', torque_headroom=0.0)
    assert error.value.joint == 'arm_1' and error.value.quantity == 'torque'
    assert abs(error.value.value) > 100.0 and error.value.limit == '100'
    assert 0.0 < error.value.t < 0.2
    # the worst sample is named, with how many exceed: not the first one over the limit
    plan = _eac(delta, limits=PAPER_LIMITS, policy='paper', enforce_limits=False,
                torque_headroom=0.0)
    torque = np.abs(plan.joints.effort[:, plan.joints.names.index('arm_1')])
    assert abs(error.value.value) == pytest.approx(torque.max(), rel=1e-12)
    assert error.value.count == int(np.sum(torque > 100.0 * (1 + 1e-9))) > 1
    assert f'the worst of {error.value.count} samples' in str(error.value)
    slow = _eac(delta, limits=CartesianLimits(10.0, 60.0), policy='paper')
    assert slow.binding_limit == 'acceleration'


def test_given_T_must_keep_the_joint_limits(delta):
    both = _eac(delta, limits=PAPER_LIMITS)
    with pytest.raises(JointLimitError):
        _eac(delta, limits=PAPER_LIMITS, T=0.95 * both.T)
    slower = _eac(delta, limits=PAPER_LIMITS, T=1.5 * both.T)
    assert slower.binding_limit == 'given' and slower.T == 1.5 * both.T


def test_joint_samples_start_and_end_at_rest_and_match_the_cartesian_samples(delta):
    result = _eac(delta, limits=PAPER_LIMITS, period=0.002)
    joints, samples = result.joints, result.cartesian.samples
    assert np.array_equal(joints.t, samples.t)
    assert np.all(np.diff(joints.t) > 0)
    for array in (joints.velocity, joints.acceleration):
        assert np.max(np.abs(array[[0, -1]])) < 1e-9
    position, _ = delta.forward_kinematics(joints.position)
    assert np.max(np.abs(position - samples.position)) < 1e-12
    summary = result.summary()
    assert set(summary['joints']) == set(delta.joint_names)
    assert summary['binding_limit'] == 'arm_1.torque' and summary['policy'] == 'both'


def test_scara_plans_with_its_joint_limits():
    robot = load_robot('scara')
    result = _eac(robot, limits=CartesianLimits(3.0, 30.0))
    assert result.binding_limit.startswith('joint_')
    check_limits(result.joints, robot.limits)


def test_bad_policy_and_missing_limits_are_typed_errors(delta):
    with pytest.raises(InvalidRequestError, match='policy'):
        _eac(delta, limits=PAPER_LIMITS, policy='fast')
    with pytest.raises(InvalidRequestError, match='limits'):
        _eac(delta, policy='both')


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(x0=st.floats(-0.25, 0.25), y0=st.floats(-0.25, 0.25), z0=st.floats(-0.9, -0.75),
       width=st.floats(0.1, 0.5), direction=st.floats(-np.pi, np.pi),
       lam=st.floats(6.0, 40.0), dz=st.floats(-0.05, 0.05), yaw=st.floats(-3.0, 3.0),
       policy=st.sampled_from(['joint', 'both']))
def test_joint_limit_T_keeps_every_limit_on_a_dense_resampling(
        delta, x0, y0, z0, width, direction, lam, dz, yaw, policy):
    height = width / lam - abs(dz) / 2  # so that lambda is inside the paper's table
    goal = (x0 + width * np.cos(direction), y0 + width * np.sin(direction), z0 + dz, yaw)
    assume(height >= 0.005 and np.all(delta.reachable(np.array([goal[:3]]))))
    try:
        result = plan_for_robot(delta, (x0, y0, z0, 0.0), goal, height, PAPER_LIMITS,
                                policy=policy)
    except (UnreachableError, SingularityError):
        assume(False)  # a lift beyond the workspace; such failures are tested on their own
    dense = result.cartesian.evaluate(np.linspace(0.0, result.T, 8 * len(result.joints.t)))
    joints = delta.joint_samples(cartesian_trajectory(dense), check=False)
    check_limits(joints, delta.limits)


def _write(tmp_path, text):
    path = tmp_path / 'robot.yaml'
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize('old, new, key', [
    ('forearm: 0.80', 'forearm: -0.8', 'geometry.forearm'),
    ('velocity: 20.0', 'velocity: .nan', 'joints[0].velocity'),
    ('position: [-0.7, 1.4]', 'position: [1.4, -0.7]', 'joints[0].position'),
    ('type: delta', 'type: hexapod', 'type'),
    ('upper_arm_mass: 1.0', 'upper_arm_mass: heavy', 'inertia.upper_arm_mass'),
    ('singularity_threshold: 0.1', 'singularity_threshold: 2', 'singularity_threshold'),
])
def test_robot_file_errors_name_the_file_key_and_range(tmp_path, delta, old, new, key):
    text = open(delta.config_file, encoding='utf-8').read()
    assert old in text
    path = _write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(ConfigurationError) as error:
        load_robot(path)
    assert error.value.key == key and error.value.file == path


def test_unknown_robot_and_missing_urdf_are_configuration_errors(tmp_path):
    with pytest.raises(ConfigurationError, match='built-in robot'):
        load_robot('hexapod')
    text = open(load_robot('scara').config_file, encoding='utf-8').read()
    path = _write(tmp_path, text.replace('urdf: scara.urdf', 'urdf: missing.urdf'))
    with pytest.raises(ConfigurationError) as error:
        load_robot(path)
    assert error.value.key == 'urdf'


def test_an_optional_jerk_limit_from_yaml_can_set_T(tmp_path, delta):
    text = open(delta.config_file, encoding='utf-8').read()
    assert text.count('acceleration: 600.0, jerk: null,') == 3
    path = _write(tmp_path, text.replace('acceleration: 600.0, jerk: null,',
                                         'acceleration: 600.0, jerk: 5000.0,'))
    robot = load_robot(path)
    assert robot.limits.joints[0].jerk == 5000.0 and robot.limits.joints[3].jerk is None
    result = _eac(robot, limits=PAPER_LIMITS)
    assert result.binding_limit == 'arm_1.jerk'
    dense = result.cartesian.evaluate(np.linspace(0.0, result.T, 4000))
    check_limits(robot.joint_samples(cartesian_trajectory(dense), check=False), robot.limits)
    assert result.joints.peaks()['arm_1']['jerk'] > 0.99 * 5000.0


def test_a_chain_joint_missing_from_the_limits_is_named(tmp_path):
    robot = load_robot('scara')
    text = open(robot.config_file, encoding='utf-8').read()
    start = text.index('  - {name: joint_2')
    end = text.index('  - {name: joint_3')
    text = text[:start] + text[end:]
    text = text.replace('urdf: scara.urdf', f'urdf: {robot.urdf}')
    text = text.replace('home: [1.0, 1.5, 0.1, 0.0]', 'home: [1.0, 0.1, 0.0]')
    with pytest.raises(ConfigurationError) as error:
        load_robot(_write(tmp_path, text))
    assert error.value.key == 'joints' and "missing: ['joint_2']" in str(error.value)


def test_warm_up_compiles_every_kernel_a_request_uses():
    count, again = compiled_again(
        ['bspline_pnp.motion.profile_kernels', 'bspline_pnp.robots.delta_kernels',
         'bspline_pnp.robots.sample_kernels'], """
        from bspline_pnp.motion import planner
        from bspline_pnp.robots import sample_kernels
        from bspline_pnp.ros.pick_place import plan_request, PoseRequest
        from bspline_pnp.ros.planner_settings import build_settings, load_values
        settings = build_settings(load_values(), 'test')
        planner.warm_up()
        sample_kernels.warm_up()
        settings.robot.warm_up()
        """, """
        plan_request(settings, PoseRequest('', (-0.3, 0.1, -0.85), (0, 0, 0, 1)),
                     PoseRequest('', (0.3, -0.1, -0.8), (0, 0, 0.3826834, 0.9238795)))
        """)
    assert count >= 5 and again == []


def test_the_deltas_compiled_grid_timing_is_the_general_path_bit_for_bit(delta):
    # DeltaRobot.grid_timing does in one call what plan_for_robot did in three (evaluate,
    # motion_and_torques, joint_cycle_time); the same T, binding and bounds, to the bit.
    from bspline_pnp.motion.planner import plan
    from bspline_pnp.robots.joint_timing import joint_cycle_time
    from bspline_pnp.robots.plan import TIMING_GRID
    rng = np.random.default_rng(25)
    limits = delta.limits.with_torque_headroom(TORQUE_HEADROOM)
    home, _ = delta.forward_kinematics(delta.home[None])
    compared = 0
    for _ in range(60):
        start = home[0] + rng.uniform([-0.3, -0.3, -0.1], [0.3, 0.3, 0.05])
        goal = home[0] + rng.uniform([-0.3, -0.3, -0.1], [0.3, 0.3, 0.05])
        yaws = rng.uniform(-1.0, 1.0, 2)
        move = plan((*start, yaws[0]), (*goal, yaws[1]), 0.02, PAPER_LIMITS)
        t = np.linspace(0.0, move.T, TIMING_GRID)
        try:
            motion, torque, gravity = delta.motion_and_torques(
                cartesian_trajectory(move.evaluate(t)))
            general = joint_cycle_time(motion, torque - gravity, gravity, move.T, limits)
        except BsplinePnpError:  # out of reach: the fused call must decline it too
            assert delta.grid_timing(move, t, limits) is None
            continue
        fused = delta.grid_timing(move, t, limits)
        assert (fused.T, fused.binding_limit, fused.bounds) == (
            general.T, general.binding_limit, general.bounds)
        compared += 1
    assert compared >= 40


def test_the_deltas_compiled_plan_samples_are_the_general_path_bit_for_bit(delta):
    # DeltaRobot.plan_joint_samples does in one call what plan_for_robot's joints_of does
    # with motion_and_torques and samples_of: the same arrays to the bit, and None wherever
    # the general path raises (a limit exceeded, out of reach) or must check on a grid.
    from bspline_pnp.motion.planner import plan
    from bspline_pnp.robots.plan import CHECKED_STEP
    rng = np.random.default_rng(26)
    limits = delta.limits.with_torque_headroom(TORQUE_HEADROOM)
    home, _ = delta.forward_kinematics(delta.home[None])
    outcomes = {'same': 0, 'refused': 0}
    for index in range(60):
        start = home[0] + rng.uniform([-0.3, -0.3, -0.1], [0.3, 0.3, 0.05])
        goal = home[0] + rng.uniform([-0.3, -0.3, -0.1], [0.3, 0.3, 0.05])
        yaws = rng.uniform(-1.0, 1.0, 2)
        move = plan((*start, yaws[0]), (*goal, yaws[1]), 0.02, PAPER_LIMITS)
        check = index % 4 != 0
        fused = delta.plan_joint_samples(move.samples, check, limits, CHECKED_STEP)
        try:
            general = delta.samples_of(*delta.motion_and_torques(
                cartesian_trajectory(move.samples))[:2], check, limits)
        except BsplinePnpError:
            assert fused is None
            outcomes['refused'] += 1
            continue
        assert fused.names == general.names
        for name in ('t', 'position', 'velocity', 'acceleration', 'jerk', 'effort'):
            assert np.array_equal(getattr(fused, name), getattr(general, name)), name
            assert not getattr(fused, name).flags.writeable
        outcomes['same'] += 1
    assert outcomes['same'] >= 12 and outcomes['refused'] >= 12, outcomes
    coarse = plan((*home[0], 0.0), (home[0, 0] + 0.2, home[0, 1], home[0, 2], 0.5), 0.02,
                  PAPER_LIMITS, period=4e-3)
    assert delta.plan_joint_samples(coarse.samples, True, limits, CHECKED_STEP) is None


def test_the_kept_timing_grid_is_linspace_bit_for_bit():
    from bspline_pnp.robots.plan import _timing_grid, TIMING_GRID
    for duration in np.random.default_rng(27).uniform(1e-3, 10.0, 500):
        grid = _timing_grid(duration)
        assert grid.tobytes() == np.linspace(0.0, duration, TIMING_GRID).tobytes()
