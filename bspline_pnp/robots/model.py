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

r"""The robot protocol: joint limits, Cartesian targets, joint samples and their checks.

A robot turns a Cartesian trajectory (the samples of a plan) into joint samples:
positions by inverse kinematics, velocities from the Jacobian, accelerations with
the :math:`\dot J \dot q` term, jerk, and feed-forward torque by inverse dynamics.
Every robot implements :class:`Robot`; the Delta and the serial chains differ only
in how they do it.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, replace
import functools
import math
from typing import Optional, Sequence

from bspline_pnp.common.errors import BranchFlipError, InvalidRequestError, JointLimitError
from bspline_pnp.motion.ppoly import readonly
from bspline_pnp.robots import sample_kernels
import numpy as np
import pinocchio as pin


QUANTITIES = ('position', 'velocity', 'acceleration', 'jerk', 'torque')
#: Largest joint change between two samples [rad or m] not explained by the velocity
#: (trapezoid rule) before it counts as a branch flip, plus a share of the step.
BRANCH_TOLERANCE = 1e-3
BRANCH_RELATIVE = 0.1
#: Sample spacing [s] above which the branch check of one grid is left to a denser one.
BRANCH_MAX_STEP = 0.005
#: The three above, as the compiled kernels take them.
BRANCH_CHECK = sample_kernels.frozen([BRANCH_TOLERANCE, BRANCH_RELATIVE, BRANCH_MAX_STEP])


@dataclass(frozen=True)
class JointLimit:
    """Limits of one joint, SI units ([rad] or [m] and their time derivatives, [N m] or [N]).

    Attributes:
        name: Joint name.
        position: (lower, upper) position limits.
        velocity: Largest |velocity|.
        acceleration: Largest |acceleration|.
        jerk: Largest |jerk|, or None for no jerk limit.
        torque: Largest |torque| (force for a prismatic joint).
    """

    name: str
    position: tuple[float, float]
    velocity: float
    acceleration: float
    jerk: Optional[float]
    torque: float


@dataclass(frozen=True)
class JointLimits:
    """The limits of every joint of a robot, in joint order."""

    joints: tuple[JointLimit, ...]

    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        """Joint names."""
        return tuple(j.name for j in self.joints)

    @functools.cached_property
    def _derived(self) -> dict:
        """What ``derived`` made (arrays, bounds, limits with headroom), by key."""
        return {}

    def derived(self, key, make):
        """Return what ``make(self)`` gives, made on the first call for ``key`` only."""
        if key not in self._derived:
            self._derived[key] = make(self)
        return self._derived[key]

    def with_torque_headroom(self, headroom: float) -> 'JointLimits':
        """Return the same limits with each torque limit reduced by the fraction ``headroom``."""
        return self.derived(('headroom', headroom), lambda limits: JointLimits(tuple(
            replace(j, torque=j.torque * (1.0 - headroom)) for j in limits.joints)))

    def outside(self, q: Sequence[float], slack: float = 0.0) -> Optional[tuple]:
        """Return (joint, value) of the first position beyond its limits by more than slack."""
        for joint, value in zip(self.joints, q):
            low, high = joint.position
            if not low - slack <= value <= high + slack:
                return joint, value
        return None

    def first_outside(self, q: Sequence[float]) -> Optional[str]:
        """Name the first joint position outside its limits, with the range; None if none."""
        found = self.outside(q)
        if found is None:
            return None
        joint, value = found
        low, high = joint.position
        return f'{joint.name} within its limits [{low:g}, {high:g}] (it is {value:g})'

    def array(self, quantity: str) -> np.ndarray:
        """Limits of one quantity for every joint, shape (n,) (position: (n, 2); no jerk: inf).

        Read-only, made once per quantity.
        """
        def make(limits):
            if quantity == 'position':
                return readonly(np.array([j.position for j in limits.joints], dtype=float))
            return readonly(np.array([math.inf if v is None else v for v in (
                getattr(j, quantity) for j in limits.joints)], dtype=float))
        return self.derived(quantity, make)

    def checked_bounds(self, quantity: str, slack: float) -> tuple[np.ndarray, ...]:
        """Bounds of ``check_limits``, made once: (low, high) for positions, else (bound,)."""
        def make(limits):
            bounds = limits.array(quantity)
            if quantity == 'position':
                out = (bounds[:, 0] - slack * np.abs(bounds[:, 0]),
                       bounds[:, 1] + slack * np.abs(bounds[:, 1]))
            else:
                out = (bounds * (1.0 + slack),)
            return tuple(sample_kernels.frozen(b) for b in out)
        return self.derived(('checked', quantity, slack), make)


@dataclass(frozen=True)
class CartesianTrajectory:
    """End-effector targets and their time derivatives in the base frame.

    Attributes:
        t: Sample times [s], shape (N,).
        position: [m], shape (N, 3); velocity, acceleration, jerk likewise.
        yaw: Yaw about z and its first three derivatives, shape (N, 4).
        full_orientation: True when the orientation was given in full (start and goal
            rotations), False when it is the yaw alone (a tool rotation may then apply).
        seed: Joint positions (n,) the path should start from where the IK has a choice
            of branch (the robot's state), or None for the robot's home pose.
        turn: With a full orientation, the rotation vector w (3,) from start to goal, the
            start rotation (3, 3) and the u-profile fraction with its three derivatives
            (N, 4) that scales w; None for the yaw alone.

    ``rotation`` (N, 3, 3) and ``angular`` (N, 3, 3: the angular velocity, acceleration
    and jerk in the base frame by sample, order and axis) are made when first read: a
    Delta reads neither.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    yaw: np.ndarray
    full_orientation: bool = False
    seed: Optional[np.ndarray] = None
    turn: Optional[tuple] = None

    @functools.cached_property
    def rotation(self) -> np.ndarray:
        """Orientation, shape (N, 3, 3)."""
        if self.turn is None:
            return rotation_z(self.yaw[:, 0])
        axis, start, phase = self.turn
        return _exp_rotation(phase[:, :1] * axis[None, :]) @ start

    @functools.cached_property
    def angular(self) -> np.ndarray:
        """Angular velocity, acceleration and jerk [rad/s^k], shape (N, 3, 3)."""
        if self.turn is None:
            angular = np.zeros((len(self.yaw), 3, 3))
            angular[:, :, 2] = self.yaw[:, 1:]
            return angular
        axis, _, phase = self.turn
        return phase[:, 1:, None] * axis[None, None, :]


def rotation_z(yaw: np.ndarray) -> np.ndarray:
    """Rotations about z by ``yaw`` [rad], shape (N,) -> (N, 3, 3)."""
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros(np.shape(yaw) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def _exp_rotation(vectors: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors, shape (N, 3) -> (N, 3, 3) (Rodrigues)."""
    angle = np.linalg.norm(vectors, axis=1)
    safe = np.where(angle > 0.0, angle, 1.0)
    axis = vectors / safe[:, None]
    k = np.zeros((len(vectors), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k = k - np.transpose(k, (0, 2, 1))
    sin, cos = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + sin * k + (1.0 - cos) * (k @ k)


def cartesian_trajectory(samples, rotation_start: Optional[np.ndarray] = None,
                         rotation_goal: Optional[np.ndarray] = None,
                         seed: Optional[np.ndarray] = None) -> CartesianTrajectory:
    """Cartesian targets from the samples of a plan.

    Without rotations the orientation is the yaw of the samples about z. With both
    rotations, the orientation turns from ``rotation_start`` to ``rotation_goal`` about
    one fixed axis by the u-profile fraction (``samples.phase``), so that it starts and
    ends at rest with the position: R(t) = exp(s(t) [w]) R_start, w = log(R_goal R_start^T).

    Args:
        samples: A plan's ``Samples``.
        rotation_start: Pick orientation in the base frame, shape (3, 3), or None.
        rotation_goal: Place orientation in the base frame, shape (3, 3), or None.
        seed: Joint positions the path should start from (the robot's state), or None.
    """
    yaw = np.stack([samples.yaw, samples.yaw_rate, samples.yaw_acceleration,
                    samples.yaw_jerk], axis=1)
    turn = None
    if rotation_start is not None or rotation_goal is not None:
        check_orientations(rotation_start, rotation_goal)
        start = _rotation('rotation_start', rotation_start)
        axis = pin.log3(_rotation('rotation_goal', rotation_goal) @ start.T)
        turn = (axis, start, np.asarray(samples.phase))
    return CartesianTrajectory(np.asarray(samples.t), np.asarray(samples.position),
                               np.asarray(samples.velocity), np.asarray(samples.acceleration),
                               np.asarray(samples.jerk), yaw, turn is not None,
                               None if seed is None else np.asarray(seed, dtype=float), turn)


def check_orientations(rotation_start, rotation_goal) -> None:
    """Raise InvalidRequestError unless both or neither are given, and both are rotations."""
    if (rotation_start is None) != (rotation_goal is None):
        raise InvalidRequestError('rotation_goal' if rotation_goal is None else 'rotation_start',
                                  None, 'a rotation matrix when the other one is given')
    if rotation_start is not None:
        _rotation('rotation_start', rotation_start)
        _rotation('rotation_goal', rotation_goal)


def _rotation(name: str, value) -> np.ndarray:
    matrix = np.asarray(value, dtype=float)
    if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
        raise InvalidRequestError(name, value, 'a finite 3x3 rotation matrix')
    error = float(np.max(np.abs(matrix @ matrix.T - np.eye(3))))
    if error > 1e-6 or np.linalg.det(matrix) < 0.0:
        raise InvalidRequestError(f'{name} orthogonality error', error, '[0, 1e-6], det = +1')
    return matrix


@dataclass(frozen=True)
class JointMotion:
    """Joint positions and time derivatives, shapes (N, n) [rad or m, /s, /s^2, /s^3]."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


@dataclass(frozen=True)
class JointSamples:
    """The joint trajectory of a plan, ready for a JointTrajectory message.

    Attributes:
        names: Joint names, length n.
        t: Times from the start of the move [s], shape (N,).
        position: [rad or m], shape (N, n).
        velocity: [rad/s or m/s], shape (N, n).
        acceleration: [rad/s^2 or m/s^2], shape (N, n).
        jerk: [rad/s^3 or m/s^3], shape (N, n).
        effort: Feed-forward torque by inverse dynamics [N m or N], shape (N, n).
    """

    names: tuple[str, ...]
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    effort: np.ndarray

    def peaks(self) -> dict:
        """Per joint peak |velocity|, |acceleration|, |jerk| and |torque|, SI units."""
        out = {}
        for index, name in enumerate(self.names):
            out[name] = {quantity: float(np.max(np.abs(getattr(self, attr)[:, index])))
                         for quantity, attr in (('velocity', 'velocity'),
                                                ('acceleration', 'acceleration'),
                                                ('jerk', 'jerk'), ('torque', 'effort'))}
        return out


class Robot(abc.ABC):
    """What the planner needs of a robot. Joint arrays have shape (N, n) in joint order.

    Attributes:
        name: Robot name from its configuration.
        limits: Joint limits.
        base_frame: Name of the frame the poses are given in.
        tip_frame: Name of the end-effector frame.
        home: Home joint positions, shape (n,).
        yaw_axis: Whether the robot turns its tool about z (4-DOF) or holds it (3-DOF).
        reference_move: The configuration's demonstration move (start, goal, height).
        modes: The end effector's lightly damped modes (``shaping.Mode``), at most one
            per axis, from the robot file's ``modes``; empty if it has none.
        config_file: The configuration file the robot was loaded from.
    """

    reference_move: Optional[dict] = None
    modes: tuple = ()
    config_file: Optional[str] = None
    name: str
    limits: JointLimits
    base_frame: str
    tip_frame: str
    home: np.ndarray
    yaw_axis: bool

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in joint order."""
        return self.limits.names

    @abc.abstractmethod
    def forward_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip position [m], shape (N, 3), and orientation, shape (N, 3, 3), of q (N, n)."""

    @abc.abstractmethod
    def inverse_kinematics(self, position: np.ndarray, rotation: np.ndarray,
                           t: Optional[np.ndarray] = None,
                           seed: Optional[np.ndarray] = None) -> np.ndarray:
        """Joint positions (N, n) for tip poses: position (N, 3) [m], rotation (N, 3, 3).

        ``t`` only labels errors with sample times; ``seed`` (n,) starts a numerical
        solver (default: the home pose). Raises a RobotError on failure.
        """

    @abc.abstractmethod
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian d(task)/dq, shape (N, m, n); the task rows are documented per robot."""

    @abc.abstractmethod
    def joint_motion(self, trajectory: CartesianTrajectory) -> JointMotion:
        """Joint positions and derivatives along a Cartesian trajectory (all checks applied)."""

    @abc.abstractmethod
    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Actuator torques [N m or N], shape (N, n), for the joint motion (N, n)."""

    @abc.abstractmethod
    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Actuator torques that hold q at rest [N m or N], shape (N, n)."""

    @abc.abstractmethod
    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations, shape (n,), of one state q, qd (n,) under torques tau (n,)."""

    @abc.abstractmethod
    def tip_acceleration(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Tool-point acceleration (3,) [m/s^2] in the base frame of one state (n,)."""

    def dynamics(self, q: np.ndarray, qd: np.ndarray,
                 tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint accelerations (n,) and tool-point acceleration (3,) of one state."""
        qdd = self.forward_dynamics(q, qd, tau)
        return qdd, self.tip_acceleration(q, qd, qdd)

    def warm_up(self) -> None:
        """Compile, or load from the cache, any compiled code this robot uses (default: none)."""

    def tool_yaw(self, q: np.ndarray) -> float:
        """Yaw of the tool about the base z axis [rad] at joint positions q (n,).

        Robots whose tool turns on a joint of its own give that joint's angle, unwrapped
        (3.2 rad after a turn across pi, not -3.08), so that the next plan starts where the
        joint is; the default is the wrapped yaw of the forward kinematics, in (-pi, pi].
        """
        _, rotation = self.forward_kinematics(np.asarray(q, dtype=float)[None])
        return float(np.arctan2(rotation[0, 1, 0], rotation[0, 0, 0]))

    @abc.abstractmethod
    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Kinetic plus potential energy [J] of one state q, qd (n,)."""

    def motion_torques(self, trajectory: CartesianTrajectory,
                       motion: JointMotion) -> tuple[np.ndarray, np.ndarray]:
        """Feed-forward torques along a motion and their gravity part, shapes (N, n)."""
        tau = self.inverse_dynamics(motion.position, motion.velocity, motion.acceleration)
        return tau, self.gravity(motion.position)

    def motion_and_torques(self, trajectory: CartesianTrajectory
                           ) -> tuple[JointMotion, np.ndarray, np.ndarray]:
        """Joint motion, feed-forward torques and their gravity part along a trajectory.

        Raises:
            RobotError: From the kinematics (unreachable, singular, branch flip).
        """
        motion = self.joint_motion(trajectory)
        return (motion, *self.motion_torques(trajectory, motion))

    def grid_timing(self, move, t: np.ndarray, limits: JointLimits):
        """Return the joint-limit CycleTime of a yaw-only move on the grid t, or None.

        A robot with a compiled form of ``plan_for_robot``'s grid timing (evaluate,
        ``motion_and_torques``, ``joint_cycle_time``) gives its result here, bit for bit;
        None (the default) where that general path must run.
        """
        return None

    def plan_joint_samples(self, samples, check: bool, limits: JointLimits,
                           check_period: float) -> Optional[JointSamples]:
        """Return the checked JointSamples of a yaw-only plan's own samples, or None.

        A robot with a compiled form of ``joint_samples`` of a plan's samples gives its
        result here, bit for bit, where those samples are at most ``check_period`` apart;
        None (the default) where the general path must run (it checks on a grid, or
        raises the error that names a sample).
        """
        return None

    def joint_samples(self, trajectory: CartesianTrajectory, check: bool = True,
                      limits: Optional[JointLimits] = None) -> JointSamples:
        """Joint samples with feed-forward torque; every sample checked against the limits.

        Args:
            trajectory: The Cartesian trajectory.
            check: Whether limits other than position are checked.
            limits: The limits to check (default: the robot's).

        Raises:
            JointLimitError: The first violated limit (joint, time, value, limit), when
                ``check`` is set; position limits are always checked.
            RobotError: From the kinematics (unreachable, singular, branch flip).
        """
        motion, effort, _ = self.motion_and_torques(trajectory)
        return self.samples_of(motion, effort, check, limits)

    def samples_of(self, motion: JointMotion, effort: np.ndarray, check: bool = True,
                   limits: Optional[JointLimits] = None) -> JointSamples:
        """Joint samples of a motion and its torques, checked as ``joint_samples`` does."""
        samples = JointSamples(self.joint_names, *(readonly(np.ascontiguousarray(a)) for a in (
            motion.t, motion.position, motion.velocity, motion.acceleration, motion.jerk,
            effort)))
        check_limits(samples, self.limits if limits is None else limits,
                     ('position',) + (QUANTITIES[1:] if check else ()))
        return samples


def check_branch(names: Sequence[str], t: np.ndarray, q: np.ndarray, qd: np.ndarray,
                 qdd: np.ndarray, flip: Optional[int] = None) -> None:
    """Raise BranchFlipError where q changes between samples more than its motion explains.

    The change predicted from the derivatives at both ends (the corrected trapezoid rule,
    exact for quintics up to O(dt^5)) is compared with the actual change. Samples further
    apart than ``BRANCH_MAX_STEP`` are not compared (that error term grows with dt^5):
    ``plan_for_robot`` checks such a plan on a grid of 1 ms as well. ``flip``: what
    ``sample_kernels.first_flip`` gave for these samples, where the caller ran it.
    """
    if len(t) < 2:
        return
    frozen = sample_kernels.frozen
    if flip is None:
        flip = sample_kernels.first_flip(frozen(t), frozen(q), frozen(qd), frozen(qdd),
                                         BRANCH_TOLERANCE, BRANCH_RELATIVE, BRANCH_MAX_STEP,
                                         np.empty(2))
    if flip < 0:
        return  # the compiled pass found nothing; the NumPy form below names a flip
    dt = np.diff(t)[:, None]
    step = dt * 0.5 * (qd[1:] + qd[:-1]) + dt * dt / 12.0 * (qdd[:-1] - qdd[1:])
    unexplained = np.abs(np.diff(q, axis=0) - step)
    tolerance = BRANCH_TOLERANCE + BRANCH_RELATIVE * np.abs(step)
    bad = np.argwhere(unexplained > tolerance)
    if bad.size:
        k, j = bad[0]
        raise BranchFlipError(names[j], float(unexplained[k, j]), float(tolerance[k, j]),
                              float(t[k + 1]))


def check_limits(samples: JointSamples, limits: JointLimits,
                 quantities: Sequence[str] = QUANTITIES, slack: float = 1e-9) -> None:
    """Raise JointLimitError for the worst sample of the first quantity that exceeds a limit.

    Quantities are checked in the order given; of the violations of one quantity the
    error names the largest relative excess (its joint, value and time) and how many
    samples of that joint exceed the limit.

    Args:
        samples: Joint samples.
        limits: The limits.
        quantities: Which quantities to check.
        slack: Relative rounding allowance on the bounds.
    """
    if not _any_beyond(samples, limits, quantities, slack):
        return
    for quantity in quantities:
        if quantity == 'position':
            bounds = limits.array('position')
            lo, hi = limits.checked_bounds('position', slack)
            values = samples.position
            span = np.maximum(bounds[:, 1] - bounds[:, 0], 1e-12)
            excess = np.maximum(lo - values, values - hi) / span
            text = [f'[{a:.6g}, {b:.6g}]' for a, b in bounds]
        else:
            values = getattr(samples, 'effort' if quantity == 'torque' else quantity)
            bound = limits.array(quantity)
            excess = np.abs(values) / limits.checked_bounds(quantity, slack)[0] - 1.0
            text = [f'{b:.6g}' for b in bound]
        bad = excess > 0.0
        if np.any(bad):
            k, j = np.unravel_index(int(np.argmax(np.where(bad, excess, -np.inf))), bad.shape)
            raise JointLimitError(samples.names[j], quantity, float(values[k, j]), text[j],
                                  float(samples.t[k]), int(np.sum(bad[:, j])))


def compiled_bounds(limits: JointLimits, check: bool,
                    slack: float = 1e-9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``check_limits``' bounds for one compiled test: (low, high, the rest (4, n) or (0, n)).

    The rows of the rest are velocity, acceleration, jerk and torque, as ``check_limits``
    checks them when ``check`` (else positions only). Made once per limits.
    """
    def make(limits):
        rest = [limits.checked_bounds(q, slack)[0] for q in QUANTITIES[1:]] if check else []
        table = np.array(rest, dtype=float).reshape(len(rest), len(limits.joints))
        return (*limits.checked_bounds('position', slack), sample_kernels.frozen(table))
    return limits.derived(('compiled bounds', check, slack), make)


def _any_beyond(samples: JointSamples, limits: JointLimits, quantities: Sequence[str],
                slack: float) -> bool:
    """Whether any sample exceeds a limit of ``check_limits`` (compiled, same arithmetic)."""
    frozen = sample_kernels.frozen
    for quantity in quantities:
        bounds = limits.checked_bounds(quantity, slack)
        if quantity == 'position':
            if sample_kernels.outside(frozen(samples.position), *bounds):
                return True
        elif sample_kernels.beyond(frozen(getattr(
                samples, 'effort' if quantity == 'torque' else quantity)), bounds[0]):
            return True
    return False
