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

"""Serial arms with six and seven joints: the pose task, orientation along the u-profile."""

from bspline_pnp.common.errors import InvalidRequestError
from bspline_pnp.motion.timing import CartesianLimits
from bspline_pnp.robots.plan import plan_for_robot
from bspline_pnp.robots.serial import default_task
from helpers import serial_arm as _arm
import numpy as np
import pinocchio as pin
import pytest


def test_the_task_rule_by_number_of_joints():
    assert [default_task(n) for n in (3, 4, 5, 6, 7)] == [
        'position', 'position_yaw', 'position_yaw', 'pose', 'pose']
    with pytest.raises(InvalidRequestError):
        default_task(2)


@pytest.mark.parametrize('joints', [6, 7])
def test_pose_ik_round_trip_near_home(tmp_path, joints):
    robot = _arm(tmp_path, joints)
    assert robot.task == 'pose'
    rng = np.random.default_rng(joints)
    q = robot.home + rng.uniform(-0.4, 0.4, (300, joints))
    position, rotation = robot.forward_kinematics(q)
    solved = robot.inverse_kinematics(position, rotation)
    back, back_rotation = robot.forward_kinematics(solved)
    assert np.max(np.abs(back - position)) < 1e-9
    angle = [np.linalg.norm(pin.log3(a.T @ b)) for a, b in zip(rotation, back_rotation)]
    assert max(angle) < 1e-9


@pytest.mark.parametrize('joints', [6, 7])
def test_orientation_turns_from_start_to_goal_with_the_u_profile(tmp_path, joints):
    robot = _arm(tmp_path, joints)
    start_q = robot.home
    goal_q = robot.home + np.array([0.6, -0.1, 0.1, 0.3, -0.2, 0.4, 0.1][:joints])
    (p0, p1), (r0, r1) = robot.forward_kinematics(np.stack([start_q, goal_q]))
    lift = 0.05
    result = plan_for_robot(robot, p0, p1, lift, CartesianLimits(1.0, 5.0),
                            rotation_start=r0, rotation_goal=r1, period=0.005)
    samples = result.cartesian.samples
    _, rotation = robot.forward_kinematics(result.joints.position)
    axis = pin.log3(r1 @ r0.T)
    for k in range(0, len(samples.t), 7):
        expected = pin.exp3(samples.phase[k, 0] * axis) @ r0
        assert np.linalg.norm(pin.log3(expected.T @ rotation[k])) < 1e-9
    assert np.linalg.norm(pin.log3(r1.T @ rotation[-1])) < 1e-9
    assert np.max(np.abs(result.joints.velocity[[0, -1]])) < 1e-9
    if joints == 7:  # redundant: the minimum-norm velocity is orthogonal to the null space
        jac = robot.jacobian(result.joints.position)
        for k in range(1, len(samples.t) - 1, 11):
            null = np.linalg.svd(jac[k])[2][-1]
            assert abs(null @ result.joints.velocity[k]) < 1e-8 * (
                1 + np.linalg.norm(result.joints.velocity[k]))


def test_rotations_must_be_given_together_and_be_rotations(tmp_path):
    robot = _arm(tmp_path, 6)
    (p0, p1), (r0, r1) = robot.forward_kinematics(np.stack([robot.home, robot.home + 0.2]))
    with pytest.raises(InvalidRequestError, match='rotation_goal'):
        plan_for_robot(robot, p0, p1, 0.05, CartesianLimits(1.0, 5.0), rotation_start=r0)
    with pytest.raises(InvalidRequestError, match='orthogonality'):
        plan_for_robot(robot, p0, p1, 0.05, CartesianLimits(1.0, 5.0), rotation_start=r0,
                       rotation_goal=2.0 * r1)
