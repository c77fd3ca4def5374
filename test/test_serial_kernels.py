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

"""The compiled serial-chain kernels against Pinocchio, on the SCARA and on random chains."""


from bspline_pnp.common.errors import ConfigurationError, SingularityError
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import CartesianLimits
from bspline_pnp.robots import serial_kernels
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.model import cartesian_trajectory, JointLimit, JointLimits
from bspline_pnp.robots.serial import SerialRobot
from helpers import compiled_again, serial_arm
import numpy as np
import pinocchio as pin
import pytest

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
TOLERANCE = 1e-10


def _random_urdf(rng, joints: int) -> str:
    """Return a random chain's URDF.

    Revolute and prismatic joints on aligned and skew axes, turned frames, full inertias
    off the joint axes, a base frame away from the world and a tool offset.
    """
    parts = ['<link name="world"/><joint name="mount" type="fixed"><parent link="world"/>'
             '<child link="base_link"/><origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.2 0.5"/></joint>'
             '<link name="base_link"/>']
    parent = 'base_link'
    for i in range(joints):
        axis = np.eye(3)[rng.integers(3)] if i % 3 == 0 else rng.normal(size=3)
        axis = axis / np.linalg.norm(axis)
        kind = 'prismatic' if i % 4 == 2 else 'revolute'
        xyz, rpy, com = rng.uniform(-0.3, 0.3, 3), rng.uniform(-1, 1, 3), rng.uniform(-.1, .1, 3)
        root = rng.normal(size=(3, 3))
        inertia = 0.01 * (root @ root.T + np.eye(3))
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'
            f'<axis xyz="{" ".join(map(str, axis))}"/>'
            '<limit lower="-3" upper="3" velocity="5" effort="100"/></joint>'
            f'<link name="l{i}"><inertial><origin xyz="{" ".join(map(str, com))}" '
            f'rpy="0.1 0.2 0.3"/><mass value="{rng.uniform(0.5, 3.0)}"/><inertia '
            f'ixx="{inertia[0, 0]}" ixy="{inertia[0, 1]}" ixz="{inertia[0, 2]}" '
            f'iyy="{inertia[1, 1]}" iyz="{inertia[1, 2]}" izz="{inertia[2, 2]}"/>'
            '</inertial></link>')
        parent = f'l{i}'
    parts.append(f'<joint name="flange" type="fixed"><parent link="{parent}"/>'
                 '<child link="tool0"/><origin xyz="0.05 0.02 0.1" rpy="0.2 0.1 -0.3"/>'
                 '</joint><link name="tool0"/>')
    return '<robot name="random">' + ''.join(parts) + '</robot>'


def _model(seed: int):
    rng = np.random.default_rng(seed)
    joints = int(rng.integers(3, 8))
    model = pin.buildModelFromXML(_random_urdf(rng, joints))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId('base_link')].copy()
    return model, data, base, rng


def _pinocchio_reference(model, data, base, tip, q, qd, qdd):
    """Pose, Jacobian, classical tip acceleration (base frame) and RNEA torques."""
    rows = []
    turn = base.rotation.T
    for a, b, c in zip(q, qd, qdd):
        jac = pin.computeFrameJacobian(model, data, a, tip, LWA)
        pose = base.inverse() * pin.updateFramePlacement(model, data, tip)
        pin.forwardKinematics(model, data, a, b, c)
        motion = pin.getFrameClassicalAcceleration(model, data, tip, LWA)
        rows.append((pose.translation, pose.rotation,
                     np.vstack([turn @ jac[:3], turn @ jac[3:]]),
                     np.concatenate([turn @ motion.linear, turn @ motion.angular]),
                     pin.rnea(model, data, a, b, c)))
    return [np.array(x) for x in zip(*rows)]


@pytest.mark.parametrize('seed', range(8))
def test_kernels_equal_pinocchio_on_random_chains(seed):
    model, data, base, rng = _model(seed)
    tip = model.getFrameId('tool0')
    chain = tuple(serial_kernels.chain_of(model, tip, base))
    n, count = model.nq, 40
    q, qd = rng.uniform(-1.5, 1.5, (count, n)), rng.uniform(-4, 4, (count, n))
    qdd = rng.uniform(-40, 40, (count, n))
    position, rotation, jac = np.empty((count, 3)), np.empty((count, 3, 3)), np.empty(
        (count, 6, n))
    serial_kernels.kinematics(chain, q, position, rotation, jac)
    motion, tau = np.empty((count, 6)), np.empty((count, n))
    serial_kernels.tip_motion(chain, q, qd, qdd, motion)
    serial_kernels.rnea(chain, q, qd, qdd, tau)
    expected = _pinocchio_reference(model, data, base, tip, q, qd, qdd)
    for name, got, want in zip(('position', 'rotation', 'jacobian', 'acceleration', 'torque'),
                               (position, rotation, jac, motion, tau), expected):
        scale = max(1.0, float(np.max(np.abs(want))))
        assert np.max(np.abs(got - want)) <= TOLERANCE * scale, name


def test_armature_enters_the_torques_as_pinocchio_has_it():
    model, data, base, rng = _model(3)
    model.armature = rng.uniform(0.01, 0.1, model.nv)
    data = model.createData()
    chain = tuple(serial_kernels.chain_of(model, model.getFrameId('tool0'), base))
    q, qd, qdd = (rng.uniform(-2, 2, (10, model.nq)) for _ in range(3))
    tau = np.empty(q.shape)
    serial_kernels.rnea(chain, q, qd, qdd, tau)
    want = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    assert np.max(np.abs(tau - want)) <= TOLERANCE * np.max(np.abs(want))


@pytest.mark.parametrize('shape', [(3, 3), (4, 4), (4, 6), (6, 6), (6, 7)])
def test_the_inverse_condition_number_equals_the_singular_value_ratio(shape):
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(300,) + shape)
    near = rng.normal(size=(100, shape[1]))  # rows 0-99: nearly dependent rows, down to 1e-7
    jac[:100, -1] = jac[:100, 0] + np.logspace(-7, -1, 100)[:, None] * near
    jac[100:110, -1] = 2.0 * jac[100:110, 0]  # singular
    got = np.empty(300)
    serial_kernels.inverse_condition(jac, got)
    singular = np.linalg.svd(jac, compute_uv=False)
    want = singular[:, -1] / singular[:, 0]
    # From the eigenvalues of J J^T: relative accuracy where it matters, about the square
    # root of the rounding (1e-8) next to zero, far below any singularity threshold.
    assert np.all(np.abs(got - want) <= TOLERANCE * want + 3e-8)
    assert np.all(got[100:110] < 3e-8)


def _reference_motion(robot, trajectory):
    """Joint motion and torques of a path the way Pinocchio gives them, sample by sample."""
    model, data, tip, base = robot.model, robot.data, robot._tip_id, robot._base
    rows = robot._rows
    turn = base.rotation.T
    q = robot.joint_motion(trajectory).position
    xd = np.concatenate([trajectory.velocity, trajectory.angular[:, 0]], axis=1)[:, rows]
    xdd = np.concatenate([trajectory.acceleration, trajectory.angular[:, 1]], axis=1)[:, rows]
    out = []
    for a, v, acc in zip(q, xd, xdd):
        jac = pin.computeFrameJacobian(model, data, a, tip, LWA)
        jac = np.vstack([turn @ jac[:3], turn @ jac[3:]])[rows]
        rate = np.linalg.pinv(jac) @ v
        pin.forwardKinematics(model, data, a, rate, np.zeros(model.nv))
        drift = pin.getFrameClassicalAcceleration(model, data, tip, LWA)
        drift = np.concatenate([turn @ drift.linear, turn @ drift.angular])[rows]
        accel = np.linalg.pinv(jac) @ (acc - drift)
        out.append((rate, accel, pin.rnea(model, data, a, rate, accel),
                    pin.computeGeneralizedGravity(model, data, a)))
    return q, [np.array(x) for x in zip(*out)]


@pytest.mark.parametrize('name', ['scara', 'arm6'])
def test_a_planned_paths_motion_and_torques_equal_pinocchios(tmp_path, name):
    robot = load_robot('scara') if name == 'scara' else serial_arm(tmp_path, 6)
    if name == 'scara':
        move = robot.reference_move
        cartesian = plan(move['start'], move['goal'], move['height'],
                         CartesianLimits(3.0, 30.0), period=1e-3)
        trajectory = cartesian_trajectory(cartesian.samples)
    else:
        goal = robot.home + np.array([0.6, -0.1, 0.1, 0.3, -0.2, 0.4])
        (p0, p1), (r0, r1) = robot.forward_kinematics(np.stack([robot.home, goal]))
        cartesian = plan(p0, p1, 0.05, CartesianLimits(1.0, 5.0), period=1e-3)
        trajectory = cartesian_trajectory(cartesian.samples, r0, r1)
    motion, tau, gravity = robot.motion_and_torques(trajectory)
    q, (qd, qdd, want_tau, want_gravity) = _reference_motion(robot, trajectory)
    back, _ = robot.forward_kinematics(motion.position)
    assert np.max(np.abs(back - trajectory.position)) <= 1e-10
    for got, want in ((motion.velocity, qd), (motion.acceleration, qdd), (tau, want_tau),
                      (gravity, want_gravity)):
        assert np.max(np.abs(got - want)) <= TOLERANCE * max(1.0, np.max(np.abs(want)))


def test_a_chain_the_kernels_cannot_follow_is_refused_with_the_file(tmp_path):
    urdf = tmp_path / 'tree.urdf'
    urdf.write_text(
        '<robot name="tree"><link name="base_link"/>'
        '<joint name="a" type="revolute"><parent link="base_link"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="5" effort="9"/></joint>'
        '<link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" '
        'iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<joint name="b" type="revolute"><parent link="l1"/><child link="l2"/>'
        '<origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" velocity="5" effort="9"/></joint>'
        '<link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" '
        'iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<joint name="c" type="revolute"><parent link="l2"/><child link="l3"/>'
        '<origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="-3" upper="3" velocity="5" effort="9"/></joint>'
        '<link name="l3"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" '
        'iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<joint name="side" type="revolute"><parent link="l1"/><child link="l4"/>'
        '<axis xyz="1 0 0"/><limit lower="-3" upper="3" velocity="5" effort="9"/></joint>'
        '<link name="l4"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" '
        'iyy="0.01" iyz="0" izz="0.01"/></inertial></link></robot>')
    names = ['a', 'b', 'c', 'side']
    limits = JointLimits(tuple(JointLimit(n, (-3.0, 3.0), 5.0, 50.0, None, 9.0) for n in names))
    with pytest.raises(ConfigurationError, match='one chain'):
        SerialRobot('tree', str(urdf), 'base_link', 'l3', names, limits, 1e-4)


def test_a_path_near_the_stretched_arm_is_refused_at_its_first_singular_sample():
    robot = load_robot('scara')
    cartesian = plan([0.0, 0.35, 0.05, 0.0], [0.598, 0.0, 0.05, 0.0], 0.025,
                     CartesianLimits(3.0, 30.0), period=1e-3)
    trajectory = cartesian_trajectory(cartesian.samples)
    with pytest.raises(SingularityError) as refused:
        robot.joint_samples(trajectory)
    # The exact measure of every sample's IK solution names the same first sample.
    k = int(np.searchsorted(trajectory.t, refused.value.t))
    assert trajectory.t[k] == refused.value.t
    threshold, robot.singularity_threshold = robot.singularity_threshold, 0.0
    q = robot.inverse_kinematics(trajectory.position[:k + 1], trajectory.rotation[:k + 1])
    measure = robot.singularity(q)
    assert np.all(measure[:k] >= threshold)
    assert measure[k] < threshold
    assert refused.value.measure == pytest.approx(measure[k], rel=1e-9)


def test_the_warm_up_compiles_every_kernel_a_serial_plan_uses():
    # read-only is part of an array's numba type: a plan's samples are read-only
    count, again = compiled_again(['bspline_pnp.robots.serial_kernels'], """
        from bspline_pnp.motion.timing import CartesianLimits
        from bspline_pnp.robots.config import load_robot
        from bspline_pnp.robots.plan import plan_for_robot
        robot = load_robot('scara')
        robot.warm_up()
        """, """
        move = robot.reference_move
        joints = plan_for_robot(robot, move['start'], move['goal'], move['height'],
                                CartesianLimits(3.0, 30.0)).joints  # read-only samples
        robot.inverse_kinematics(*robot.forward_kinematics(joints.position))
        robot.inverse_dynamics(joints.position, joints.velocity, joints.acceleration)
        """)
    assert count >= 6 and again == []
