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

"""Settings of the simulator: parameters as data, loaded from YAML and validated once.

Same file layout as the planner's (``simulator_node: ros__parameters: ...``); the
default file is ``config/simulator.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from typing import Optional, Sequence

from bspline_pnp.common.data_files import config_dir
from bspline_pnp.common.errors import ConfigurationError, InvalidRequestError
from bspline_pnp.common.parameters import ParameterSpec, read_parameter_file
from bspline_pnp.robots.model import Robot
from bspline_pnp.simulation.closed_loop import BACKENDS, Compliance, FEED_FORWARD, \
    SimulationSettings
import numpy as np


NODE_NAME = 'simulator_node'
DEFAULT_FILE = 'simulator.yaml'

PARAMETERS = (
    ParameterSpec('robot', 'string', 'delta', '',
                  "robot: a built-in name ('delta', 'scara') or a robot YAML file",
                  read_only=True),
    ParameterSpec('dt', 'double', 0.001, 's', 'integration and control step', 0.0, 0.001,
                  True, read_only=True),
    ParameterSpec('servo_period', 'double', 0.00025, 's',
                  "the drive's servo loop step (PD and feed-forward torque held over it); dt "
                  'must be a whole multiple; dt: a loop closed at the control rate', 0.0,
                  0.001, True, read_only=True),
    ParameterSpec('kp', 'double_array', [3000.0, 3000.0, 3000.0, 2.0], 'N m/rad or N/m',
                  'proportional gains, one per joint', 0.0, 1e7),
    ParameterSpec('kd', 'double_array', [40.0, 40.0, 40.0, 0.06], 'N m s/rad or N s/m',
                  'derivative gains, one per joint', 0.0, 1e5),
    ParameterSpec('feed_forward', 'string', 'trajectory', '',
                  "feed-forward torque: the trajectory's effort, inverse dynamics or none",
                  choices=FEED_FORWARD),
    ParameterSpec('backend', 'string', 'compiled', '',
                  'Delta dynamics: compiled closed form or Pinocchio (about 100x slower)',
                  choices=BACKENDS),
    ParameterSpec('frequency_u', 'double', 0.0, 'Hz', 'plant mode along u (horizontal); 0: '
                  "the robot file's horizontal mode (frequency and damping)", 0.0, 500.0),
    ParameterSpec('frequency_v', 'double', 0.0, 'Hz', 'plant mode along v (vertical); 0: '
                  "the robot file's vertical mode", 0.0, 500.0),
    ParameterSpec('damping_u', 'double', 0.03, '',
                  'damping ratio of the u plant mode (with frequency_u > 0)', 0.0, 1.0, True,
                  high_open=True),
    ParameterSpec('damping_v', 'double', 0.03, '',
                  'damping ratio of the v plant mode (with frequency_v > 0)', 0.0, 1.0, True,
                  high_open=True),
    ParameterSpec('residual_window', 'double', 2.0, 's',
                  'window after the end of a move for residual vibration', 0.0, 10.0, True),
    ParameterSpec('settle_threshold', 'double', 0.5, 'm/s^2',
                  'end-effector acceleration below which a move has settled', 0.0, 1e3, True),
    ParameterSpec('start_tolerance', 'double', 0.01, 'rad or m',
                  'largest distance of a trajectory start from the simulated state', 0.0,
                  10.0, True),
    # Bounded so that what one trajectory costs stays bounded: measured here, a 60 s,
    # 100,000-point trajectory took 1.3 s to take in (on a thread of its own, beside the
    # control loop) and 130 MB while it executed.
    ParameterSpec('max_duration', 'double', 60.0, 's',
                  'longest trajectory accepted (its last time_from_start)', 0.0, 60.0, True),
    ParameterSpec('max_points', 'integer', 100_000, '', 'most points a trajectory may have',
                  1, 100_000),
    ParameterSpec('real_time_factor', 'double', 1.0, '',
                  'simulated seconds per wall second; 0: as fast as possible', 0.0, 1000.0),
    ParameterSpec('joint_state_rate', 'double', 100.0, 'Hz',
                  'rate of joint_states and end-effector acceleration (simulated time)', 0.0,
                  1000.0, True, read_only=True),
    ParameterSpec('home', 'double_array', [], 'rad or m',
                  "start and hold pose after a restart; empty: the robot's home", -1e3, 1e3,
                  read_only=True),
)
SPECS = {spec.name: spec for spec in PARAMETERS}


@dataclass(frozen=True)
class SimulatorConfig:
    """Validated simulator settings with the loaded robot.

    Attributes:
        values: Every parameter value by name.
        robot: The robot model.
        simulation: Controller, integration and evaluation settings.
        home: The start and hold pose, shape (n,).
    """

    values: dict
    robot: Robot
    simulation: SimulationSettings
    home: np.ndarray


def default_file() -> str:
    """Return the path of the package's simulator file (``config/simulator.yaml``)."""
    return os.path.join(config_dir(), DEFAULT_FILE)


def load_values(path: Optional[str] = None, namespace: str = '/',
                others: Sequence[str] = ()) -> dict:
    """Read and check a simulator file; parameters it does not set keep their defaults."""
    return read_parameter_file(path or default_file(), NODE_NAME, PARAMETERS, namespace,
                               others)


def plant_compliance(robot: Robot, values: dict, source: str) -> Compliance:
    """Return the plant's modes: the file's where its frequency is set, else the robot's.

    Raises:
        ConfigurationError: A frequency left at 0 for an axis the robot file has no mode on.
    """
    by_axis = {mode.axis: mode for mode in robot.modes}
    out = []
    for suffix, axis in (('u', 'horizontal'), ('v', 'vertical')):
        frequency = values[f'frequency_{suffix}']
        if frequency > 0.0:
            out.append((frequency, values[f'damping_{suffix}']))
        elif axis in by_axis:
            out.append((by_axis[axis].frequency, by_axis[axis].damping))
        else:
            raise ConfigurationError(source, f'frequency_{suffix}', frequency,
                                     f'(0, 500] Hz: the robot {robot.name} has no {axis} mode '
                                     'in its file')
    (frequency_u, damping_u), (frequency_v, damping_v) = out
    return Compliance(frequency_u, frequency_v, damping_u, damping_v)


def build_config(values: dict, source: str, robot: Optional[Robot] = None) -> SimulatorConfig:
    """Check every value (gains and home sized to the robot) and freeze the result.

    Raises:
        ConfigurationError: A value out of range or a robot file that does not load.
    """
    from bspline_pnp.robots.config import load_robot
    checked = {name: SPECS[name].check(values[name], source) for name in SPECS}
    robot = load_robot(checked['robot']) if robot is None else robot
    n = len(robot.joint_names)
    for name in ('kp', 'kd'):
        if len(checked[name]) != n:
            raise ConfigurationError(source, name, checked[name],
                                     f'{n} values, one per joint of {robot.name}')
    home = np.array(checked['home'] or robot.home, dtype=float)
    if len(home) != n:
        raise ConfigurationError(source, 'home', checked['home'],
                                 f'empty or {n} values, one per joint of {robot.name}')
    bad = robot.limits.first_outside(home)
    if bad is not None:
        raise ConfigurationError(source, 'home', checked['home'], bad)
    compliance = plant_compliance(robot, checked, source)
    simulation = SimulationSettings(checked['dt'], tuple(checked['kp']), tuple(checked['kd']),
                                    checked['feed_forward'], compliance,
                                    checked['residual_window'], checked['settle_threshold'],
                                    checked['start_tolerance'], checked['backend'],
                                    checked['max_duration'], checked['max_points'],
                                    checked['servo_period'])
    try:
        simulation.substeps
    except InvalidRequestError as error:
        raise ConfigurationError(source, 'servo_period', checked['servo_period'],
                                 error.allowed) from None
    return SimulatorConfig(checked, robot, simulation, home)
