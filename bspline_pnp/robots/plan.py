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

"""The plan facade for a robot: a Cartesian plan, its joint trajectory and the cycle time.

``plan_for_robot`` plans the Cartesian move (``planner.plan``), turns it into joint
samples with feed-forward torque (``robots``), and sets T by the timing policy:

* ``paper``: T from the Cartesian limits (Eq. 26); joint limits are only checked;
* ``joint``: T from the joint limits alone (velocity, acceleration, jerk, torque);
* ``both`` (default): the larger of the two.

Every sample of the result is checked against every joint limit; a violation is a
JointLimitError and nothing is returned.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from bspline_pnp.common.errors import InvalidRequestError, require_finite
from bspline_pnp.common.records import replaced
from bspline_pnp.motion.planner import Plan, plan, retime
from bspline_pnp.motion.ppoly import readonly
from bspline_pnp.motion.shaping import shapers_for
from bspline_pnp.motion.timing import CartesianLimits, CycleTime, NEED_SLOPE, \
    shortest_feasible
from bspline_pnp.robots.joint_timing import joint_cycle_time
from bspline_pnp.robots.model import cartesian_trajectory, check_orientations, JointSamples, Robot
import numpy as np


POLICIES = ('paper', 'joint', 'both')
#: Samples of the uniform grid on which the joint-limit T is found.
TIMING_GRID = 401


#: Fraction of each torque limit kept free for the drive's feedback: the one default of
#: the planner node, ``plan --robot``, ``simulate`` and the studies.
TORQUE_HEADROOM = 0.1
#: Joint limits and branch continuity are checked on samples at most this far apart [s],
#: whatever the output period.
CHECK_PERIOD = 1e-3
#: Samples this close are checked themselves (else a grid of CHECK_PERIOD is), rounding kept.
CHECKED_STEP = CHECK_PERIOD * 1.000001
#: Fixed-point steps and relative tolerance of a shaped move's joint-limit T.
SHAPED_JOINT_STEPS = 8
#: The growth of a shaped move's joint-limit need with T against its Cartesian need's
#: (the first step of the joint-limit search; it does not change the result).
JOINT_GROWTH = 0.5
SHAPED_JOINT_TOLERANCE = 1e-3


@dataclass(frozen=True)
class RobotPlan:
    """A planned move for one robot.

    Attributes:
        robot: Robot name.
        policy: Timing policy ('paper', 'joint' or 'both').
        cartesian: The Cartesian plan, with the final T and binding limit.
        joints: Joint samples at the plan's sample times, with feed-forward torque.
    """

    robot: str
    policy: str
    cartesian: Plan
    joints: JointSamples

    @property
    def T(self) -> float:  # noqa: N802 - the paper's symbol
        """Cycle time [s]."""
        return self.cartesian.T

    @property
    def binding_limit(self) -> str:
        """The limit that set T: a Cartesian one, '<joint>.<quantity>', 'given' or 'none'."""
        return self.cartesian.binding_limit

    def summary(self) -> dict:
        """Return the Cartesian summary, plus the robot, the policy and the joint peaks."""
        out = self.cartesian.summary()
        out['robot'] = self.robot
        out['policy'] = self.policy
        out['joints'] = self.joints.peaks()
        return out


def plan_for_robot(robot: Robot, start: Sequence[float], goal: Sequence[float], height: float,
                   limits: Optional[CartesianLimits] = None, policy: str = 'both',
                   rotation_start: Optional[np.ndarray] = None,
                   rotation_goal: Optional[np.ndarray] = None,
                   T: Optional[float] = None,  # noqa: N803
                   enforce_limits: bool = True, torque_headroom: float = TORQUE_HEADROOM,
                   seed: Optional[np.ndarray] = None, shaping: str = 'none',
                   modes: Optional[tuple] = None, **options) -> RobotPlan:
    """Plan a pick-and-place move for a robot, timed by its joint limits and/or Eq. 26.

    Args:
        robot: The robot.
        start: Pick pose (x, y, z[, yaw]) in the robot's base frame [m, rad].
        goal: Place pose (x, y, z[, yaw]) [m, rad].
        height: Clearance of the middle via point above the higher end [m].
        limits: Cartesian limits; needed by the 'paper' and 'both' policies.
        policy: 'paper', 'joint' or 'both' (see the module docs).
        rotation_start: Full pick orientation (3, 3) for arms with a 'pose' task.
        rotation_goal: Full place orientation (3, 3).
        T: Cycle time to use [s]; it must keep every limit.
        enforce_limits: Whether joint velocity, acceleration, jerk and torque limits are
            checked (positions always are); off for studies that run a given T anyway.
        torque_headroom: Fraction of each torque limit kept free for the feedback of the
            drive, in [0, 0.9]: the feed-forward torque stays within (1 - headroom) times
            the limit (default ``TORQUE_HEADROOM``).
        seed: Joint positions of the robot at the start (its state), so that an arm with
            several IK branches starts on the one it is on; None: the robot's home pose.
        shaping: 'none', 'zv', 'zvd' or 'ei': shape the move for the modes (see
            ``motion.shaping``); the joint-limit T of a shaped move is the fixed point of
            the time scaling (its shape depends on T), checked on every sample.
        modes: The modes to shape for (default: the robot file's ``modes``).
        **options: Passed to ``planner.plan`` (eta, period, method, table, k,
            out_of_domain, w_a).

    Raises:
        InvalidRequestError: A bad argument (named, with its range).
        RobotError: Unreachable, singular, branch flip, IK failure or a joint limit.
    """
    if policy not in POLICIES:
        raise InvalidRequestError('policy', policy, ', '.join(POLICIES))
    headroom = require_finite('torque_headroom', torque_headroom, '[0, 0.9]')
    if not 0.0 <= headroom <= 0.9:
        raise InvalidRequestError('torque_headroom', headroom, '[0, 0.9]')
    limits_of_joints = robot.limits.with_torque_headroom(headroom)
    cartesian_limits = None if policy == 'joint' else limits
    if cartesian_limits is None and policy != 'joint':
        raise InvalidRequestError('limits', None, f'CartesianLimits for the {policy} policy')
    check_orientations(rotation_start, rotation_goal)
    orientation = (rotation_start, rotation_goal)
    shapers = shapers_for(shaping, robot.modes if modes is None else tuple(modes))
    if shapers is not None:
        options['shapers'] = shapers

    def checked_motion(move: Plan):
        """Joint motion, torques and gravity on the samples whose limits are checked.

        Those are the plan's own samples, or a grid of CHECK_PERIOD where the output grid
        is coarser (it would miss peaks and branch flips between its samples). Returns
        (motion, torque, gravity, whether they are the plan's samples).
        """
        samples = move.samples
        own = len(samples.t) < 2 or float(np.max(np.diff(samples.t))) <= CHECKED_STEP
        grid = samples if own else move.evaluate(np.linspace(0.0, move.T, int(np.ceil(
            move.T / CHECK_PERIOD)) + 1))
        return (*robot.motion_and_torques(cartesian_trajectory(grid, *orientation, seed)), own)

    def joints_of(move: Plan, checked=None) -> JointSamples:
        if checked is None and rotation_start is None:
            fused = robot.plan_joint_samples(move.samples, enforce_limits, limits_of_joints,
                                             CHECKED_STEP)
            if fused is not None:
                return fused
        motion, torque, _, own = checked_motion(move) if checked is None else checked
        checked_samples = robot.samples_of(motion, torque, enforce_limits, limits_of_joints)
        if own:
            return checked_samples
        return robot.joint_samples(cartesian_trajectory(move.samples, *orientation, seed),
                                   False, limits_of_joints)

    if T is not None:
        final = plan(start, goal, height, cartesian_limits, T=T, **options)
        return RobotPlan(robot.name, policy, final, joints_of(final))
    reference = plan(start, goal, height, cartesian_limits,
                     T=None if cartesian_limits is not None else 1.0, **options)
    if reference.profile is None or policy == 'paper':
        return RobotPlan(robot.name, policy, reference, joints_of(reference))
    bounds = dict(reference.timing.bounds) if cartesian_limits is not None else {}
    if shapers is not None:
        period = options.get('period', 1e-3)
        final, joint, checked = _shaped_joint_timing(
            reference, lambda duration: retime(reference, duration, cartesian_limits, period),
            checked_motion, limits_of_joints, cartesian_limits is not None, policy)
        bounds.update(joint.bounds)
        binding = (reference.binding_limit if final is reference and policy == 'both'
                   else joint.binding_limit)
        final = replaced(final, timing=CycleTime(final.T, binding, bounds))
        return RobotPlan(robot.name, policy, final, joints_of(final, checked))

    t = _timing_grid(reference.T)
    joint = robot.grid_timing(reference, t, limits_of_joints) if rotation_start is None else None
    if joint is None:
        motion, torque, gravity = robot.motion_and_torques(
            cartesian_trajectory(reference.evaluate(t), *orientation, seed))
        joint = joint_cycle_time(motion, torque - gravity, gravity, reference.T,
                                 limits_of_joints)
    bounds.update(joint.bounds)
    if policy == 'both' and joint.T <= reference.T:
        timing = CycleTime(reference.T, reference.binding_limit, bounds)
        final = reference
    else:
        timing = CycleTime(joint.T, joint.binding_limit, bounds)
        if reference.method == 'bspline' and cartesian_limits is not None:
            final = retime(reference, joint.T, cartesian_limits, options.get('period', 1e-3))
        else:
            final = plan(start, goal, height, cartesian_limits, T=joint.T, **options)
    final = replaced(final, timing=timing)
    return RobotPlan(robot.name, policy, final, joints_of(final))


_GRID_STEPS = readonly(np.arange(TIMING_GRID, dtype=float))


def _timing_grid(duration: float) -> np.ndarray:
    """Return ``np.linspace(0, duration, TIMING_GRID)``, bit for bit, from a kept arange."""
    t = _GRID_STEPS * (duration / (TIMING_GRID - 1))
    t[-1] = duration
    return t


def _shaped_joint_timing(reference: Plan, plan_at, checked_motion, limits, cartesian: bool,
                         policy: str):
    """Find the joint-limit T of a shaped move: (final plan, joint CycleTime, its motion).

    A shaped move does not scale uniformly with T (its impulse times are absolute), so T
    is the shortest at which the time scaling of the move built for it asks for no more
    time. Each step builds the move at the output period and times it on the very
    samples that are checked, so the last step is the result. Never shorter than the
    Cartesian limits allow (the reference's T), nor than the shaper delay.
    """
    floor = reference.T if cartesian else reference.shaper_delay * (1.0 + 1e-6)

    def evaluate(duration: float):
        duration = max(duration, floor)
        move = reference if duration == reference.T else plan_at(duration)
        checked = checked_motion(move)
        motion, torque, gravity, _ = checked
        timing = joint_cycle_time(motion, torque - gravity, gravity, move.T, limits)
        return timing.T, (move, timing, checked)

    need, payload = evaluate(reference.T)
    if policy == 'both' and need <= reference.T:
        return payload
    # The need grows with T like the Cartesian timing's did, at about half its rate (both
    # follow the move's peaks, and the growth falls as the move lengthens against the
    # shaper delay; measured on the benchmark moves): the first step goes past the time
    # scaling's need by that growth, and the steps after it are local.
    growth = reference.profile.growth
    slope = NEED_SLOPE if math.isnan(growth) else JOINT_GROWTH * growth
    start = need + slope / (1.0 - slope) * max(need - reference.T, 0.0)
    found = shortest_feasible(evaluate, max(start, floor), SHAPED_JOINT_TOLERANCE,
                              SHAPED_JOINT_STEPS, slope=slope)
    if found is None:
        raise InvalidRequestError('shaping', reference.shaping, 'a shaping whose move keeps '
                                  'the joint limits', f'no feasible T in {SHAPED_JOINT_STEPS} '
                                  'steps')
    return found[1]
