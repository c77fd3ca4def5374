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

"""Settings of the planner node: parameters as data, loaded from YAML and validated once.

Each parameter has a type, a default, a unit, a range and a one-line description
(:data:`PARAMETERS`). A planner file is in the ROS 2 parameter-file layout, so the same
file serves ``--params-file`` on a full ROS install::

    planner_node:
      ros__parameters:
        robot: delta
        v_max: 10.0

:func:`load_values` reads and checks such a file (an error names the file, the key, the
value and the allowed range); :func:`build_settings` turns checked values into a frozen
:class:`PlannerSettings` holding the loaded robot, table and limits. The node uses the
same two functions for runtime ``set_parameters``, so a change applies whole or not at all.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import os
from typing import Any, Optional, Sequence

from bspline_pnp.common.data_files import config_dir
from bspline_pnp.common.errors import BsplinePnpError, ConfigurationError, DomainError, \
    InvalidRequestError
from bspline_pnp.common.parameters import ParameterSpec, read_parameter_file
from bspline_pnp.motion.lookup import load_table, LookupTable
from bspline_pnp.motion.shaping import SHAPINGS
from bspline_pnp.motion.timing import CartesianLimits
from bspline_pnp.robots.model import Robot
from bspline_pnp.robots.plan import TORQUE_HEADROOM


NODE_NAME = 'planner_node'
DEFAULT_FILE = 'planner.yaml'


PARAMETERS = (
    ParameterSpec('robot', 'string', 'delta', '',
                  "robot: a built-in name ('delta', 'scara') or a robot YAML file"),
    ParameterSpec('policy', 'string', 'both', '',
                  'cycle time from Eq. 26 (paper), the joint limits (joint) or the larger (both)',
                  choices=('paper', 'joint', 'both')),
    ParameterSpec('torque_headroom', 'double', TORQUE_HEADROOM, '',
                  'fraction of each torque limit kept free for the drive feedback', 0.0, 0.9),
    ParameterSpec('shaping', 'string', 'none', '',
                  "shape every move for the robot file's modes: none, zv, zvd or ei (longer by "
                  'the shaper delay; see docs/shaping.md)', choices=SHAPINGS),
    ParameterSpec('base_frame', 'string', '', '',
                  "frame of the request poses; empty: the robot's base frame"),
    ParameterSpec('v_max', 'double', 10.0, 'm/s', 'Cartesian speed limit [v]',
                  1e-3, 1e3),
    ParameterSpec('a_max', 'double', 160.0, 'm/s^2', 'Cartesian acceleration limit [a]',
                  1e-3, 1e5),
    ParameterSpec('j_max', 'double', 0.0, 'm/s^3', 'Cartesian jerk limit; 0: none',
                  0.0, 1e9),
    ParameterSpec('yaw_rate_max', 'double', 0.0, 'rad/s', 'tool yaw rate limit; 0: none',
                  0.0, 1e4),
    ParameterSpec('yaw_acc_max', 'double', 0.0, 'rad/s^2',
                  'tool yaw acceleration limit; 0: none', 0.0, 1e6),
    ParameterSpec('height', 'double', 0.025, 'm',
                  'clearance h of the middle via point above the higher end', 0.0, 5.0, True),
    ParameterSpec('eta', 'double', 0.5, '', 'lift-off ratio eta of Eq. 11', 0.0, 1.0, True,
                  high_open=True),
    ParameterSpec('table', 'string', 'default', '',
                  "look-up table of k1*, k2*: 'default' (lambda 0-1000), 'paper' (Table 2, "
                  'lambda 5-42), a file name in config/ or a path'),
    ParameterSpec('out_of_domain', 'string', 'error', '',
                  'lambda outside the table: refuse (error) or optimize online (optimize)',
                  choices=('error', 'optimize')),
    ParameterSpec('w_a', 'double', 0.0, '',
                  "weight of F_a for online optimization; 0: the table's", 0.0, 1.0),
    ParameterSpec('period', 'double', 0.001, 's', 'sample period of the joint trajectory '
                  '(limits are checked every 1 ms whatever it is)', 1e-4, 0.1),
    ParameterSpec('stamp_policy', 'string', 'zero', '',
                  'JointTrajectory header.stamp: zero (start on receipt) or now (plan time + '
                  'start_delay)', choices=('zero', 'now')),
    ParameterSpec('start_delay', 'double', 0.0, 's',
                  "with stamp_policy 'now': delay from planning to the start of the move",
                  0.0, 60.0),
    ParameterSpec('durability', 'string', 'volatile', '',
                  'QoS durability of joint_trajectory and planned_path (transient_local '
                  "needs stamp_policy 'now')", choices=('volatile', 'transient_local'),
                  read_only=True),
    ParameterSpec('queue_depth', 'integer', 10, '',
                  'queue depth of the published topics (joint_trajectory and planned_path '
                  'keep the last 1 with transient_local)', 1, 1000, read_only=True),
    ParameterSpec('service_queue_depth', 'integer', 0, '',
                  'requests plan_pick_place queues while it is busy: 0 keeps them all '
                  '(KEEP_ALL history); N keeps the last N, and the middleware drops older '
                  'pipelined requests silently (their clients wait in vain)', 0, 10000,
                  read_only=True),
    ParameterSpec('wait_for_subscribers', 'integer', 0, '',
                  'plan_pick_place is offered only once joint_trajectory is matched with at '
                  'least this many subscriptions (the simulator, a drive bridge, the '
                  'controller, a recorder), or after subscriber_timeout; 0: do not wait', 0,
                  100, read_only=True),
    ParameterSpec('subscriber_timeout', 'double', 10.0, 's',
                  'longest wait for the trajectory subscribers; then the service is '
                  'offered with an ERROR', 0.0, 600.0, read_only=True),
    ParameterSpec('effort', 'string', 'none', '',
                  'feed-forward torque in the trajectory points: none (what a position or '
                  "velocity joint_trajectory_controller accepts) or feed_forward (an 'effort' "
                  'command interface)', choices=('none', 'feed_forward')),
    ParameterSpec('point_tolerance', 'double', 0.0, 'rad or m',
                  'send only the points whose quintic interpolation (the '
                  "joint_trajectory_controller's) reproduces every planned sample within "
                  'this, per joint; 0: every sample (needs effort: none)', 0.0, 0.1),
    ParameterSpec('state_tolerance', 'double', 0.01, 'rad',
                  'largest joint distance of a request start from the robot state on '
                  'joint_states; 0: do not check', 0.0, 10.0),
    ParameterSpec('path_tolerance', 'double_array', [0.1], 'rad or m',
                  'a move is aborted if a joint leaves the planned path by more (one value '
                  'for all joints, or one per joint)', 0.0, 10.0, True),
    ParameterSpec('goal_tolerance', 'double_array', [0.01], 'rad or m',
                  'a move is executed once every joint is this close to the goal, at rest '
                  '(one value for all joints, or one per joint)', 0.0, 10.0, True),
    ParameterSpec('goal_time', 'double', 0.5, 's',
                  'how long after T a move may take to reach the goal', 0.0, 60.0),
    ParameterSpec('dwell', 'double', 0.0, 's',
                  'a request that arrives while a move of ours executes is planned from its '
                  'goal and starts this long after it ends (the gripper at the pick or place)',
                  0.0, 60.0),
    ParameterSpec('state_timeout', 'double', 0.5, 's',
                  'oldest joint state a plan may use (50 periods of a 100 Hz driver); older: '
                  'refused; 0: any age', 0.0, 60.0),
    ParameterSpec('still_velocity', 'double', 0.02, 'rad/s or m/s',
                  'fastest joint speed of a robot at rest: a faster robot that no plan of '
                  'ours explains is not planned from; 0: not checked', 0.0, 10.0),
    ParameterSpec('state_wait', 'double', 2.0, 's',
                  'plan_pick_place is offered once a joint state of the robot has arrived, '
                  'or after this long without one (then with a WARN status)', 0.0, 60.0,
                  read_only=True),
    ParameterSpec('status_period', 'double', 1.0, 's',
                  'period of the status report on /diagnostics', 0.0, 60.0, True),
    ParameterSpec('quaternion_tolerance', 'double', 0.01, '',
                  '| |q| - 1 | above this is refused; above 1e-6 q is normalized with a '
                  'warning', 0.0, 0.5, True),
)
SPECS = {spec.name: spec for spec in PARAMETERS}


@dataclass(frozen=True)
class PlannerSettings:
    """Validated settings with what they load.

    Attributes:
        values: Every parameter value by name.
        robot: The loaded robot model.
        table: The loaded look-up table.
        limits: Cartesian limits.
        base_frame: The frame request poses must be in (or empty).
    """

    values: dict
    robot: Robot
    table: LookupTable
    limits: CartesianLimits
    base_frame: str

    @functools.cached_property
    def plan_options(self) -> dict:
        """Return the options of ``plan_for_robot`` these settings give, but the seed (kept).

        Made once; a caller copies it before adding to it.
        """
        return {'eta': self.eta, 'period': self.period, 'table': self.table,
                'out_of_domain': self.out_of_domain,
                'w_a': self.w_a if self.w_a > 0.0 else None,
                'torque_headroom': self.torque_headroom, 'shaping': self.shaping}

    def __getattr__(self, name: str) -> Any:
        """Give parameter values as attributes (``settings.eta``)."""
        values = self.__dict__.get('values', {})
        if name in values:
            return values[name]
        raise AttributeError(name)


def default_file() -> str:
    """Return the path of the package's planner file (``config/planner.yaml``)."""
    return os.path.join(config_dir(), DEFAULT_FILE)


def load_values(path: Optional[str] = None, namespace: str = '/',
                others: Sequence[str] = ()) -> dict:
    """Read and check a planner file; parameters it does not set keep their defaults.

    Raises:
        ConfigurationError: Unreadable or malformed YAML, an unknown key, or a value
            out of range (names the file, key, value and allowed range).
    """
    return read_parameter_file(path or default_file(), NODE_NAME, PARAMETERS, namespace,
                               others)


def build_settings(values: dict, source: str) -> PlannerSettings:
    """Check every value, load the robot and the table, and freeze the result.

    Args:
        values: Parameter values by name (all of them).
        source: Where the values came from, for error messages (a file, or
            '<parameters>').

    Raises:
        ConfigurationError: A value out of range, a robot or table file that does not load,
            or an inconsistent combination.
    """
    from bspline_pnp.robots.config import load_robot
    checked = {name: SPECS[name].check(values[name], source) for name in SPECS}
    if checked['durability'] == 'transient_local' and checked['stamp_policy'] != 'now':
        raise ConfigurationError(source, 'stamp_policy', checked['stamp_policy'],
                                 "'now' with durability transient_local, so that a late "
                                 'subscriber can see that a plan is stale')
    if checked['point_tolerance'] > 0.0 and checked['effort'] != 'none':
        # the controller interpolates effort linearly, and positions not at all, when the
        # points carry effort: fewer points would change the torque it applies
        raise ConfigurationError(source, 'point_tolerance', checked['point_tolerance'],
                                 "0 with effort 'feed_forward' (fewer points need effort "
                                 "'none')")
    robot = load_robot(checked['robot'])
    for name in ('path_tolerance', 'goal_tolerance'):
        if len(checked[name]) not in (1, len(robot.joint_names)):
            raise ConfigurationError(source, name, checked[name],
                                     f'1 value, or {len(robot.joint_names)} (one per joint '
                                     f'of {robot.name})')
    try:
        table = load_table(checked['table'])
    except BsplinePnpError as error:
        raise ConfigurationError(source, 'table', checked['table'],
                                 f'a loadable look-up table ({error})') from None
    optional = {name: (checked[name] or None)
                for name in ('j_max', 'yaw_rate_max', 'yaw_acc_max')}
    limits = CartesianLimits(checked['v_max'], checked['a_max'], **optional)
    if checked['out_of_domain'] == 'error':
        for key, wanted, made in (('eta', checked['eta'], table.eta),
                                  ('w_a', checked['w_a'] or table.w_a, table.w_a)):
            if abs(wanted - made) > 1e-9:
                raise ConfigurationError(
                    source, key, checked[key], f"{made:g} (the table {checked['table']} was "
                    "made for it), or out_of_domain 'optimize'")
    settings = PlannerSettings(checked, robot, table, limits,
                               checked['base_frame'] or robot.base_frame)
    _check_reference_move(settings, source)
    return settings


def _check_reference_move(settings: PlannerSettings, source: str) -> None:
    """Refuse settings that make no plan at all: tried on the robot's reference move.

    Only a refusal of the settings themselves counts (too many samples for the limits
    and the period, a bad option); a move the robot cannot make (a joint limit, the
    workspace) or a lambda outside the table depends on the move and is not refused.
    """
    from bspline_pnp.robots.plan import plan_for_robot
    move = settings.robot.reference_move
    if move is None:
        return
    try:
        plan_for_robot(settings.robot, move['start'], move['goal'], settings.height,
                       settings.limits, settings.policy, eta=settings.eta,
                       period=settings.period, table=settings.table,
                       out_of_domain=settings.out_of_domain,
                       w_a=settings.w_a if settings.w_a > 0.0 else None,
                       torque_headroom=settings.torque_headroom, shaping=settings.shaping)
    except DomainError:
        return
    except InvalidRequestError as error:
        raise ConfigurationError(source, 'settings', 'the reference move of '
                                 f'{settings.robot.name}',
                                 f'settings that can plan it ({type(error).__name__}: '
                                 f'{error})') from None
    except BsplinePnpError:  # the robot cannot make this move with them: not a refusal
        return
