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

"""Kinematics of the built-in robots: round trips, Jacobians, joint derivatives, failures."""

from bspline_pnp.common.errors import BranchFlipError, IKConvergenceError, SingularityError, \
    UnreachableError
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.model import cartesian_trajectory, check_branch, rotation_z
from bspline_pnp.robots.plan import plan_for_robot
import numpy as np
import pytest


@pytest.fixture(scope='module')
def delta():
    return load_robot('delta')


@pytest.fixture(scope='module')
def scara():
    return load_robot('scara')


def _yaw(rotation):
    return np.arctan2(rotation[:, 1, 0], rotation[:, 0, 0])


def _delta_workspace(robot, count, rng):
    """Random reachable, non-singular tool poses inside the Delta's working cylinder."""
    radius = 0.55 * np.sqrt(rng.uniform(0, 1, 4 * count))
    angle = rng.uniform(-np.pi, np.pi, 4 * count)
    candidate = np.column_stack([radius * np.cos(angle), radius * np.sin(angle),
                                 rng.uniform(-1.05, -0.65, 4 * count)])
    inside = candidate[robot.reachable(candidate)]
    assert len(inside) >= count
    return inside[:count]


def test_delta_fk_inverts_ik_over_10000_workspace_points(delta):
    rng = np.random.default_rng(7)
    position = _delta_workspace(delta, 10_000, rng)
    yaw = rng.uniform(-3.0, 3.0, len(position))
    q = delta.inverse_kinematics(position, rotation_z(yaw), seed=np.zeros(4))
    back, rotation = delta.forward_kinematics(q)
    assert np.max(np.abs(back - position)) < 1e-9
    assert np.max(np.abs(np.angle(np.exp(1j * (_yaw(rotation) - yaw))))) < 1e-9


def test_scara_fk_inverts_ik_over_10000_workspace_points(scara):
    rng = np.random.default_rng(8)
    limits = scara.limits.array('position')
    q = rng.uniform(limits[:, 0], limits[:, 1], (10_000, 4))
    q[:, 1] = np.sign(q[:, 1]) * np.maximum(np.abs(q[:, 1]), 0.3)  # away from the straight arm
    position, rotation = scara.forward_kinematics(q)
    solved = scara.inverse_kinematics(position, rotation)
    back, back_rotation = scara.forward_kinematics(solved)
    assert np.max(np.abs(back - position)) < 1e-9
    yaw_error = np.angle(np.exp(1j * (_yaw(back_rotation) - _yaw(rotation))))
    assert np.max(np.abs(yaw_error)) < 1e-9


def test_scara_ik_returns_the_in_limit_branch_whenever_there_is_one(scara):
    # Poses made from in-limit joint values on both elbows: the IK from the home seed (the
    # elbow-left one) must return an in-limit solution for every one (before: 2 pi-shifted
    # or other-elbow solutions outside the limits for about a quarter of them).
    rng = np.random.default_rng(13)
    limits = scara.limits.array('position')
    q = rng.uniform(limits[:, 0], limits[:, 1], (400, 4))
    q[:, 1] = np.sign(q[:, 1]) * np.maximum(np.abs(q[:, 1]), 0.3)
    position, rotation = scara.forward_kinematics(q)
    solved = scara.inverse_kinematics(position, rotation)
    assert np.all(scara.within_limits(solved))
    back, _ = scara.forward_kinematics(solved)
    assert np.max(np.abs(back - position)) < 1e-9
    # the robot's own branch is kept when it is seeded with it
    own = scara.inverse_kinematics(position, rotation, seed=q[0])
    np.testing.assert_allclose(own[0], q[0], atol=1e-7)


def test_scara_plan_follows_an_in_limit_branch_and_starts_on_the_robots(scara):
    # From home the path IK put joint_2 at 4.97 rad (beyond 2.5) for this move.
    limits = CartesianLimits(3.0, 30.0)
    result = plan_for_robot(scara, (0.45, 0.15, 0.02, -0.8), (-0.25, 0.35, 0.12, 0.8), 0.025,
                            limits)
    assert np.all(scara.within_limits(result.joints.position))
    # a robot standing on the other elbow at the start plans from there (its own branch)
    move = ((0.3, 0.3, 0.05, 0.0), (0.4, -0.2, 0.05, 0.0), 0.025, limits)
    home = plan_for_robot(scara, *move).joints.position[0]
    position, rotation = scara.forward_kinematics(home[None])
    other = [b for b in scara.branches(position[0], rotation[0], home)
             if abs(b[1] - home[1]) > 0.5]
    assert other, 'the start pose has a second in-limit branch'
    again = plan_for_robot(scara, *move, seed=other[0])
    np.testing.assert_allclose(again.joints.position[0], other[0], atol=1e-7)
    assert np.sign(again.joints.position[-1, 1]) == np.sign(other[0][1]) != np.sign(home[1])


def _fd_jacobian(robot, q, step=1e-6):
    columns = []
    for j in range(q.shape[1]):
        dq = np.zeros_like(q)
        dq[:, j] = step
        plus, r_plus = robot.forward_kinematics(q + dq)
        minus, r_minus = robot.forward_kinematics(q - dq)
        rows = [(plus - minus) / (2 * step)]
        if robot.yaw_axis:
            rows.append(((_yaw(r_plus) - _yaw(r_minus)) / (2 * step))[:, None])
        columns.append(np.concatenate(rows, axis=1))
    return np.stack(columns, axis=2)


@pytest.mark.parametrize('name', ['delta', 'scara'])
def test_jacobian_matches_central_differences(name):
    robot = load_robot(name)
    move = robot.reference_move
    samples = plan(move['start'], move['goal'], move['height'], PAPER_LIMITS,
                   period=0.01).samples
    q = robot.joint_motion(cartesian_trajectory(samples)).position
    analytic = robot.jacobian(q)
    numeric = _fd_jacobian(robot, q)
    scale = np.max(np.abs(analytic), axis=(1, 2), keepdims=True)
    assert np.max(np.abs(analytic - numeric) / scale) < 1e-6


@pytest.mark.parametrize('name', ['delta', 'scara'])
def test_joint_derivatives_match_differences_of_ik_positions(name):
    robot = load_robot(name)
    move = robot.reference_move
    limits = PAPER_LIMITS if name == 'delta' else CartesianLimits(3.0, 30.0)
    samples = plan(move['start'], move['goal'], move['height'], limits, period=1e-5).samples
    motion = robot.joint_motion(cartesian_trajectory(samples))
    t = motion.t
    inner = slice(5, -5)
    for value, derivative in ((motion.position, motion.velocity),
                              (motion.velocity, motion.acceleration)):
        numeric = np.gradient(value, t, axis=0)[inner]
        scale = np.max(np.abs(derivative), axis=0) + 1e-12
        assert np.max(np.abs(numeric - derivative[inner]) / scale) < 1e-5
    if name == 'delta':  # the Delta's jerk is exact, not a difference
        numeric = np.gradient(motion.acceleration, t, axis=0)[inner]
        scale = np.max(np.abs(motion.jerk), axis=0) + 1e-12
        assert np.max(np.abs(numeric - motion.jerk[inner]) / scale) < 1e-5


def test_compiled_delta_conversion_matches_the_numpy_form(delta):
    samples = plan((-0.3, 0.1, -0.85, 0.2), (0.35, -0.05, -0.75, -0.5), 0.06, PAPER_LIMITS,
                   period=5e-4).samples
    trajectory = cartesian_trajectory(samples)
    fast, fast_tau, fast_gravity = delta.motion_and_torques(trajectory)
    motion = delta.joint_motion(trajectory)
    tau, gravity = delta.motion_torques(trajectory, motion)
    pairs = [(fast.position, motion.position), (fast.velocity, motion.velocity),
             (fast.acceleration, motion.acceleration), (fast.jerk, motion.jerk),
             (fast_tau, tau), (fast_gravity, gravity)]
    for compiled, reference in pairs:
        scale = np.max(np.abs(reference))
        np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize('threshold, error', [(0.0, UnreachableError), (0.3, SingularityError)])
def test_compiled_delta_conversion_hands_failures_to_the_typed_errors(threshold, error):
    robot = load_robot('delta')
    robot.singularity_threshold = threshold or robot.singularity_threshold
    height = 0.5 if error is UnreachableError else 0.02
    samples = plan((-0.35, 0.0, -0.8), (0.5, 0.0, -0.9), height, PAPER_LIMITS,
                   k=(0.31, 0.12)).samples
    with pytest.raises(error) as raised:
        robot.joint_samples(cartesian_trajectory(samples), check=False)
    assert 0.0 <= raised.value.t <= samples.t[-1]


def test_unreachable_pose_is_a_typed_error(delta, scara):
    with pytest.raises(UnreachableError) as error:
        delta.inverse_kinematics(np.array([[0.0, 0.0, -1.3]]), rotation_z(np.zeros(1)))
    assert error.value.position == (0.0, 0.0, -1.3)
    assert '[0.45, 1.15]' in str(error.value)
    with pytest.raises(IKConvergenceError) as error:
        scara.inverse_kinematics(np.array([[0.8, 0.0, 0.1]]), rotation_z(np.zeros(1)))
    assert error.value.residual > error.value.tolerance


def test_path_leaving_the_workspace_mid_move_names_the_sample_time(delta):
    samples = plan((-0.35, 0.0, -0.8), (0.35, 0.0, -0.8), 0.5, PAPER_LIMITS,
                   k=(0.31, 0.12)).samples
    with pytest.raises(UnreachableError) as error:
        delta.joint_motion(cartesian_trajectory(samples))
    assert 0.0 < error.value.t < samples.t[-1]


def test_pose_near_a_singularity_is_refused(delta):
    pose = np.array([[0.5, 0.0, -0.9]])
    measure = delta.singularity(delta.inverse_kinematics(pose, rotation_z(np.zeros(1))))[0]
    assert 0.1 < measure < 0.3
    strict = load_robot('delta')
    strict.singularity_threshold = 0.3
    with pytest.raises(SingularityError) as error:
        strict.inverse_kinematics(pose, rotation_z(np.zeros(1)))
    assert error.value.measure == pytest.approx(measure)
    assert error.value.threshold == 0.3


def test_ik_that_does_not_converge_is_a_typed_error():
    robot = load_robot('scara')
    robot.ik = type(robot.ik)(tolerance=1e-11, max_iterations=1, damping=1e-10)
    with pytest.raises(IKConvergenceError) as error:
        robot.inverse_kinematics(np.array([[0.1, 0.4, 0.1]]), rotation_z(np.ones(1)))
    assert error.value.iterations == 1


def test_branch_flip_between_samples_is_detected(delta):
    t = np.linspace(0.0, 0.01, 11)
    q = np.zeros((11, 4))
    q[6:, 1] = 0.8  # the elbow jumps with no velocity to explain it
    with pytest.raises(BranchFlipError) as error:
        check_branch(delta.joint_names, t, q, np.zeros_like(q), np.zeros_like(q))
    assert error.value.joint == 'arm_2' and error.value.t == pytest.approx(t[6])
    check_branch(delta.joint_names, t, np.outer(t, np.ones(4)), np.ones((11, 4)),
                 np.zeros((11, 4)))


def test_a_path_that_jumps_is_a_branch_flip(delta):
    samples = plan((-0.2, 0.0, -0.8), (0.2, 0.0, -0.8), 0.03, PAPER_LIMITS).samples
    trajectory = cartesian_trajectory(samples)
    position = np.array(trajectory.position)
    position[len(position) // 2:, 2] -= 0.05
    jumped = type(trajectory)(**{**trajectory.__dict__, 'position': position})
    with pytest.raises(BranchFlipError):
        delta.joint_motion(jumped)


def test_three_axis_delta_refuses_a_yaw_change(tmp_path):
    text = open(load_robot('delta').config_file, encoding='utf-8').read()
    text = text.replace('rotation_axis: true', 'rotation_axis: false')
    text = text.replace('  - {name: tool_rotation, position: [-6.3, 6.3], velocity: 30.0, '
                        'acceleration: 600.0,\n     jerk: null, torque: 3.0}\n', '')
    path = tmp_path / 'delta3.yaml'
    path.write_text(text)
    robot = load_robot(str(path))
    assert robot.joint_names == ('arm_1', 'arm_2', 'arm_3')
    samples = plan((-0.2, 0, -0.8, 0.0), (0.2, 0, -0.8, 0.5), 0.03, PAPER_LIMITS).samples
    with pytest.raises(ValueError, match='yaw change'):
        robot.joint_motion(cartesian_trajectory(samples))
    flat = plan((-0.2, 0, -0.8), (0.2, 0, -0.8), 0.03, PAPER_LIMITS).samples
    assert robot.joint_motion(cartesian_trajectory(flat)).position.shape[1] == 3
