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

"""Dynamics of the built-in robots: consistency with Pinocchio, energy, gravity by hand."""

from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.delta import GRAVITY
from bspline_pnp.robots.integrator import rk4_step
from bspline_pnp.robots.model import cartesian_trajectory
import numpy as np
import pinocchio as pin
import pytest


def _states(robot, count=25, seed=3):
    """Joint states along the reference move, with random velocities and accelerations."""
    move = robot.reference_move
    samples = plan(move['start'], move['goal'], move['height'], CartesianLimits(3.0, 30.0),
                   period=0.005).samples
    motion = robot.joint_motion(cartesian_trajectory(samples))
    rng = np.random.default_rng(seed)
    index = rng.choice(len(motion.t), count, replace=False)
    q = motion.position[index]
    return q, rng.normal(0, 2.0, q.shape), rng.normal(0, 50.0, q.shape)


@pytest.mark.parametrize('name', ['delta', 'scara'])
def test_forward_dynamics_inverts_inverse_dynamics(name):
    robot = load_robot(name)
    q, qd, qdd = _states(robot)
    tau = robot.inverse_dynamics(q, qd, qdd)
    for k in range(len(q)):
        back = robot.forward_dynamics(q[k], qd[k], tau[k])
        assert np.max(np.abs(back - qdd[k])) <= 1e-9 * max(1.0, np.max(np.abs(qdd[k])))


def test_delta_closed_form_equals_pinocchio_rnea_through_the_closed_chain():
    robot = load_robot('delta')
    q, qd, qdd = _states(robot)
    closed_form = robot.inverse_dynamics(q, qd, qdd)
    for k in range(len(q)):
        x, xd, jc = robot.tree_state(q[k], qd[k])
        _, _, _, pdd = robot._platform_motion(q[k:k + 1], qd[k:k + 1], qdd[k:k + 1])
        xdd = np.concatenate([qdd[k, :3], pdd[0], qdd[k, 3:]])
        reference = jc.T @ pin.rnea(robot.model, robot.data, x, xd, xdd)
        assert np.max(np.abs(reference - closed_form[k])) < 1e-10 * np.max(np.abs(reference))


def _energy_drift(robot, q, qd, seconds, dt=1e-3):
    zero = np.zeros(len(q))
    start = robot.energy(q, qd)
    for _ in range(int(round(seconds / dt))):
        q, qd = rk4_step(lambda a, b: robot.forward_dynamics(a, b, zero), q, qd, dt)
    return abs(robot.energy(q, qd) - start) / abs(start), q


def test_delta_free_motion_conserves_energy_over_one_second():
    robot = load_robot('delta')
    # Drifting without gravity stays in the workspace: switch it off in the Pinocchio model
    # and in the compiled closed form (its gravity and the arms' gravity moment).
    robot.model.gravity.linear = np.zeros(3)
    robot.kernel_parameters[[4, 7]] = 0.0
    qd = np.array([0.4, -0.3, 0.1, 2.0])
    drift, q = _energy_drift(robot, robot.home.copy(), qd, 1.0)
    assert np.max(np.abs(q - robot.home)) > 0.1  # it did move
    assert drift < 1e-6


def test_scara_free_motion_with_gravity_conserves_energy_over_one_second():
    robot = load_robot('scara')
    drift, _ = _energy_drift(robot, robot.home.copy(), np.array([1.0, -2.0, 0.0, 3.0]), 1.0)
    assert drift < 1e-6


def test_delta_gravity_torques_at_rest_match_a_hand_calculation():
    robot = load_robot('delta')
    g, m = robot.geometry, robot.inertia
    z = -0.85
    q = robot.inverse_kinematics(np.array([[0.0, 0.0, z]]), np.eye(3)[None])[0]
    theta = q[0]
    assert np.allclose(q[:3], theta)  # the symmetric pose
    # Arm 1 lies in the x-z plane: elbow, forearm vector s and elbow velocity per unit rate.
    elbow = np.array([g.base_radius + g.upper_arm * np.cos(theta), 0.0,
                      -g.upper_arm * np.sin(theta)])
    s = np.array([g.platform_radius, 0.0, z]) - elbow
    de = np.array([-g.upper_arm * np.sin(theta), 0.0, -g.upper_arm * np.cos(theta)])
    # Virtual work: the three arms share the platform weight; dz/dtheta = (s . E')/s_z.
    platform = m.platform_mass + m.payload_mass + 3 * (1 - m.elbow_fraction) * m.forearm_mass
    share = platform * GRAVITY * (s @ de) / s[2] / 3.0
    arm = -(m.upper_arm_mass * m.upper_arm_com
            + m.elbow_fraction * m.forearm_mass * g.upper_arm) * GRAVITY * np.cos(theta)
    expected = share + arm
    assert robot.gravity(q[None])[0, :3] == pytest.approx([expected] * 3, rel=1e-12)
    assert robot.gravity(q[None])[0, 3] == 0.0


def test_scara_gravity_torques_at_rest_match_a_hand_calculation():
    robot = load_robot('scara')
    tau = robot.gravity(robot.home[None])[0]
    # Only the quill (axis pointing down) carries weight: link_3 and link_4, 1.5 kg.
    assert tau == pytest.approx([0.0, 0.0, -1.5 * 9.81, 0.0], abs=1e-12)


def test_delta_reference_move_torques_are_feed_forward_of_the_plan():
    robot = load_robot('delta')
    move = robot.reference_move
    samples = plan(move['start'], move['goal'], move['height'], PAPER_LIMITS).samples
    joints = robot.joint_samples(cartesian_trajectory(samples), check=False)
    assert joints.effort.shape == (len(samples.t), 4)
    rest = robot.gravity(joints.position[[0, -1]])
    assert np.allclose(joints.effort[[0, -1]], rest, atol=1e-9)  # starts and ends at rest


def test_delta_torques_from_the_platform_motion_equal_inverse_dynamics():
    robot = load_robot('delta')
    move = robot.reference_move
    samples = plan(move['start'], move['goal'], move['height'], PAPER_LIMITS).samples
    trajectory = cartesian_trajectory(samples)
    motion = robot.joint_motion(trajectory)
    tau, gravity = robot.motion_torques(trajectory, motion)
    reference = robot.inverse_dynamics(motion.position, motion.velocity, motion.acceleration)
    assert np.max(np.abs(tau - reference)) < 1e-9 * np.max(np.abs(reference))
    assert np.max(np.abs(gravity - robot.gravity(motion.position))) < 1e-10
