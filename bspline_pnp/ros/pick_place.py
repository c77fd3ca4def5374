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

"""One pick-and-place request, ROS-free: pose checks, then the robot plan.

The planner node converts messages to :class:`PoseRequest` and back; everything that can
go wrong with a request is decided here and raised as a typed error:

* ``frame_id`` must be empty or the configured base frame (there is no TF look-up);
* positions and quaternions must be finite; a quaternion whose norm is 0 or further than
  ``quaternion_tolerance`` from 1 is refused, one closer is normalized with a warning
  (above 1e-6);
* both poses must be reachable (checked before planning, so that the error is about
  the pose and not about the path);
* with the robot's state known (``joint_states``), the start must be within
  ``state_tolerance`` of it (joint distance), and a start left out (see
  :func:`from_current_state`) means "from where the robot is"; a tool on its own rotation joint
  is planned from that joint's unwrapped angle, so a plan after a turn across pi starts
  where the joint is, not 2 pi away;
* robots with a yaw task (the Delta, the SCARA) take the rotation about z only: a pose
  tilted by more than :data:`TILT_TOLERANCE` is refused; arms with a pose task take the
  full orientation, which turns from start to goal with the u-profile.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
import time
from typing import Optional, Sequence

from bspline_pnp.common.errors import BsplinePnpError, InvalidRequestError, require_finite
from bspline_pnp.robots.model import cartesian_trajectory
from bspline_pnp.robots.plan import plan_for_robot, RobotPlan
from bspline_pnp.ros.planner_settings import PlannerSettings
import numpy as np


#: Largest tilt of the tool z axis from the base z axis accepted for a yaw-only robot [rad].
TILT_TOLERANCE = 1e-3
#: The warning of a plan made while the robot's state is unknown begins with this.
NO_STATE = 'no joint state received on joint_states'
#: Quaternions whose norm differs from 1 by more than this are normalized with a warning.
NORM_WARNING = 1e-6
#: Where a plan's start came from (``start_source`` of the per-plan report).
START_FROM_STATE = 'robot state'
START_CHECKED = 'request, checked against the robot state'
START_UNCHECKED = 'request, no robot state'
#: ... of a request that arrived while a move of ours executed (followed by its plan id).
START_QUEUED = 'the goal of plan'


@dataclass(frozen=True)
class PoseRequest:
    """A pose as it arrives: frame, position [m] and quaternion (x, y, z, w)."""

    frame_id: str
    position: Sequence[float]
    orientation: Sequence[float]


@dataclass(frozen=True)
class PlanOutcome:
    """A successful plan with what was noticed on the way.

    Attributes:
        result: The robot plan.
        via_orientation: Tool orientation at the via points P1..P5 as quaternions (x, y,
            z, w), shape (5, 4).
        warnings: Human-readable warnings (a normalized quaternion, ...).
        plan_time: Wall time of the planning [s].
        start_source: Where the start came from: ``'robot state'`` (start left out),
            ``'request, checked against the robot state'`` or ``'request, no robot state'``.
        rotations: The start and goal rotations of an arm with a 'pose' task, else
            (None, None): the tool turns by the samples' yaw.
    """

    result: RobotPlan
    via_orientation: np.ndarray
    warnings: tuple[str, ...]
    plan_time: float
    start_source: str = START_UNCHECKED
    rotations: tuple = (None, None)

    @functools.cached_property
    def orientation(self) -> np.ndarray:
        """Tool orientation at every sample as quaternions (x, y, z, w), shape (N, 4).

        Made when first asked for (by the dense path, after the service has answered).
        """
        return _quaternions(self.result.cartesian.samples, *self.rotations)


def quaternion_to_rotation(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_to_quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """Return the unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (3, 3)."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 0.0))
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = (*v, (m[k, j] - m[j, k]) / s)
    q = np.array(q) / np.linalg.norm(q)
    return tuple(float(c) for c in (q if q[3] >= 0.0 else -q))


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by yaw [rad] about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def check_pose(name: str, pose: PoseRequest, settings: PlannerSettings,
               warnings: list) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and rotation (3, 3) of a request pose, or a typed error naming it."""
    if pose.frame_id not in ('', settings.base_frame):
        raise InvalidRequestError(f'{name}.header.frame_id', pose.frame_id,
                                  f"'' or '{settings.base_frame}'",
                                  'poses must be in the base frame (there is no TF look-up)')
    position = np.array([require_finite(f'{name}.position.{axis}', value)
                         for axis, value in zip('xyz', pose.position)])
    x, y, z, w = quaternion = [require_finite(f'{name}.orientation.{axis}', value)
                               for axis, value in zip('xyzw', pose.orientation)]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    tolerance = settings.quaternion_tolerance
    if not abs(norm - 1.0) <= tolerance:
        raise InvalidRequestError(f'{name}.orientation norm', norm,
                                  f'[{1 - tolerance:g}, {1 + tolerance:g}]',
                                  'a unit quaternion (x, y, z, w)')
    if abs(norm - 1.0) > NORM_WARNING:
        warnings.append(f'{name}.orientation had norm {norm:.9g}; normalized')
    return position, quaternion_to_rotation([c / norm for c in quaternion])


def _pose_task(settings: PlannerSettings) -> bool:
    return getattr(settings.robot, 'task', None) == 'pose'


def from_current_state(pose: Optional[PoseRequest]) -> bool:
    """Whether a request start means "from the robot's current state".

    That is None, a quaternion of all zeros, or the message default (frame '', position 0,
    identity orientation), which is what an omitted ``start`` is in ``ros2 service call``;
    the base frame's origin is outside the workspace of a Delta or a SCARA.
    """
    if pose is None or not any(float(c) != 0.0 for c in pose.orientation):
        return True
    return (pose.frame_id == '' and all(float(c) == 0.0 for c in pose.position)
            and tuple(float(c) for c in pose.orientation) == (0.0, 0.0, 0.0, 1.0))


def _start_from_state(settings: PlannerSettings, state: Optional[np.ndarray]):
    if state is None:
        raise InvalidRequestError('start', 'omitted (from the current state)',
                                  'a start pose while no state is known',
                                  'no JointState of the robot has arrived on joint_states yet')
    position, rotation = settings.robot.forward_kinematics(state[None])
    return position[0], rotation[0]


def _check_start_distance(settings: PlannerSettings, position, rotation,
                          state: np.ndarray, queued: str = '') -> None:
    tolerance = settings.state_tolerance
    if tolerance <= 0.0:
        return
    q = settings.robot.inverse_kinematics(position[None], rotation[None], seed=state)[0]
    gaps = np.abs(q - state)
    worst = int(np.argmax(gaps))
    if gaps[worst] > tolerance:
        raise InvalidRequestError(
            'start distance from the robot state', float(gaps[worst]),
            f'[0, {tolerance:g}] rad (state_tolerance)',
            (f'the move under way (plan {queued}) does not end at the start: '
             if queued else 'the robot is not at the start: ')
            + f'{settings.robot.joint_names[worst]} is at {state[worst]:.6g} there, the '
            f'start needs {q[worst]:.6g}; plan from the current state (leave start out) or '
            'move the robot there first')


def plan_request(settings: PlannerSettings, start: Optional[PoseRequest], goal: PoseRequest,
                 state: Optional[np.ndarray] = None, queued: str = '') -> PlanOutcome:
    """Check a request and plan it with the settings' robot, limits and policies.

    Args:
        settings: The planner settings.
        start: Pick pose, or None (or a zero quaternion) for "from the current state".
        goal: Place pose.
        state: The robot's joint positions (n,) in its joint order, or None if unknown.
        queued: The id of the plan under way whose goal ``state`` is, if it is one (the
            move is planned to follow it); '' if ``state`` is the robot's.

    Raises:
        InvalidRequestError: A bad pose (frame, non-finite value, quaternion, tilt), a start
            too far from the robot's state, or no state for a plan from it.
        BsplinePnpError: Any error of the planner or the robot (typed, with its numbers).
    """
    began = time.perf_counter()
    warnings: list[str] = []
    if from_current_state(start):
        p0, r0 = _start_from_state(settings, state)
        source = START_FROM_STATE
    else:
        source = START_CHECKED if state is not None else START_UNCHECKED
        p0, r0 = check_pose('start', start, settings, warnings)
        if state is None:
            if settings.state_tolerance > 0.0:
                warnings.append(f'{NO_STATE}: planned from the requested start without '
                                'checking where the robot is')
        else:
            _check_start_distance(settings, p0, r0, state, queued)
    p1, r1 = check_pose('goal', goal, settings, warnings)
    try:
        result, rotations = _planned(settings, p0, r0, p1, r1, state)
    except BsplinePnpError:
        # An end out of reach is named as such (the start if both are), not by what the
        # path's planning met first.
        settings.robot.inverse_kinematics(np.stack([p0, p1]), np.stack([r0, r1]), seed=state)
        raise
    via = _quaternions(result.cartesian.evaluate(result.cartesian.via_times), *rotations)
    if queued:
        source = f'{START_QUEUED} {queued}'
    return PlanOutcome(result, via, tuple(warnings), time.perf_counter() - began, source,
                       rotations)


def _planned(settings: PlannerSettings, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray,
             r1: np.ndarray, state: Optional[np.ndarray]):
    """Plan from the checked ends with the settings: (the RobotPlan, the rotations)."""
    options = dict(settings.plan_options, seed=state)
    if _pose_task(settings):
        # The orientation turns about one axis; its angle plays the part of the yaw change.
        angle = math.acos(max(-1.0, min(1.0, (np.trace(r1 @ r0.T) - 1.0) / 2.0)))
        return plan_for_robot(settings.robot, (*p0, 0.0), (*p1, angle), settings.height,
                              settings.limits, settings.policy, rotation_start=r0,
                              rotation_goal=r1, **options), (r0, r1)
    else:
        yaws = []
        for name, rotation in (('start', r0), ('goal', r1)):
            tilt = math.acos(max(-1.0, min(1.0, rotation[2, 2])))
            if tilt > TILT_TOLERANCE:
                raise InvalidRequestError(f'{name}.orientation tilt', tilt,
                                          f'[0, {TILT_TOLERANCE:g}] rad',
                                          f'{settings.robot.name} turns its tool about z only')
            yaws.append(math.atan2(rotation[1, 0], rotation[0, 0]))
        if state is not None:  # start where the tool joint is, not a turn away from it
            turns = round((settings.robot.tool_yaw(state) - yaws[0]) / (2.0 * math.pi))
            yaws[0] += 2.0 * math.pi * turns
        return plan_for_robot(settings.robot, (*p0, yaws[0]), (*p1, yaws[1]),
                              settings.height, settings.limits, settings.policy,
                              **options), (None, None)


def _quaternions(samples, rotation_start, rotation_goal) -> np.ndarray:
    """Tool orientation quaternions (N, 4) of plan samples (yaw, or turning rotations)."""
    if rotation_start is None:
        half = np.multiply(samples.yaw, 0.5)
        out = np.zeros((len(half), 4))
        np.sin(half, out=out[:, 2])
        np.cos(half, out=out[:, 3])
        return out
    rotation = cartesian_trajectory(samples, rotation_start, rotation_goal).rotation
    return np.array([rotation_to_quaternion(r) for r in rotation])
