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

"""Robot configurations: YAML files loaded once into validated robot models.

A robot file (format ``bspline_pnp.robot/1``) names the robot type (``delta`` or
``serial``), its frames, its joints with their limits, and the type's own data
(dimensions and masses of a Delta; URDF, task and IK settings of a serial chain).
Built-in robots are found by name in the package's ``config`` folder as
``robot_<name>.yaml``: ``delta`` (the default) and ``scara``. Every error names the
file, the key, the value and the allowed range.
"""

from __future__ import annotations

import math
import os
from typing import Any, Optional

from bspline_pnp.common.data_files import config_dir
from bspline_pnp.common.errors import ConfigurationError
from bspline_pnp.common.yaml_files import read_yaml
from bspline_pnp.motion.shaping import AXES, Mode
from bspline_pnp.robots.delta import DeltaGeometry, DeltaInertia, DeltaRobot
from bspline_pnp.robots.model import JointLimit, JointLimits, Robot
from bspline_pnp.robots.serial import IKSettings, SerialRobot, TASKS
import numpy as np


FORMAT = 'bspline_pnp.robot/1'
#: Largest magnitude of any number of a robot file, in its SI unit (m, kg, kg m^2, rad/s,
#: N m, Hz ...): far beyond any robot, and small enough that the products and squares the
#: kinematics and dynamics form of them stay finite (1e300 m overflowed a square).
LARGEST = 1e6
BUILTIN = ('delta', 'scara')
DEFAULT_ROBOT = 'delta'


class _Reader:
    """Typed access to one mapping of a configuration file, with errors that name the key."""

    def __init__(self, file: str, data: Any, prefix: str = ''):
        if not isinstance(data, dict):
            raise ConfigurationError(file, prefix or '<root>', data, 'a mapping')
        self.file, self.data, self.prefix = file, data, prefix

    def key(self, name: str) -> str:
        return f'{self.prefix}.{name}' if self.prefix else name

    def raw(self, name: str, default: Any = KeyError) -> Any:
        if name not in self.data:
            if default is KeyError:
                raise ConfigurationError(self.file, self.key(name), None, 'a value (missing)')
            return default
        return self.data[name]

    def number(self, name: str, low: float = 0.0, high: float = LARGEST, default: Any = KeyError,
               low_open: bool = True) -> Optional[float]:
        value = self.raw(name, default)
        if value is None and default is None:
            return None
        allowed = f'{"(" if low_open else "["}{low:g}, {high:g}]'
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigurationError(self.file, self.key(name), value, f'a number in {allowed}')
        value = float(value)
        if not (math.isfinite(value) and (value > low if low_open else value >= low)
                and value <= high):
            raise ConfigurationError(self.file, self.key(name), value, allowed)
        return value

    def text(self, name: str, default: Any = KeyError) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str) or not value:
            raise ConfigurationError(self.file, self.key(name), value, 'a non-empty string')
        return value

    def flag(self, name: str, default: Any = KeyError) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise ConfigurationError(self.file, self.key(name), value, 'true or false')
        return value

    def vector(self, name: str, size: int, default: Any = KeyError) -> Optional[np.ndarray]:
        value = self.raw(name, default)
        if value is None and default is None:
            return None
        try:
            array = np.array(value, dtype=float)
        except (TypeError, ValueError):
            array = np.full(0, math.nan)
        if array.shape != (size,) or not np.all(np.abs(array) <= LARGEST):
            raise ConfigurationError(self.file, self.key(name), value,
                                     f'a list of {size} numbers in [-{LARGEST:g}, {LARGEST:g}]')
        return array

    def child(self, name: str) -> '_Reader':
        return _Reader(self.file, self.raw(name), self.key(name))


def _joint_limits(reader: _Reader) -> JointLimits:
    entries = reader.raw('joints')
    if not isinstance(entries, list) or not entries:
        raise ConfigurationError(reader.file, 'joints', entries, 'a non-empty list of joints')
    joints = []
    for index, entry in enumerate(entries):
        joint = _Reader(reader.file, entry, f'joints[{index}]')
        name = joint.text('name')
        position = joint.vector('position', 2)
        if not position[0] < position[1]:
            raise ConfigurationError(reader.file, joint.key('position'), position.tolist(),
                                     '[lower, upper] with lower < upper')
        joints.append(JointLimit(name, (float(position[0]), float(position[1])),
                                 joint.number('velocity'), joint.number('acceleration'),
                                 joint.number('jerk', default=None), joint.number('torque')))
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise ConfigurationError(reader.file, 'joints', names, 'unique joint names')
    return JointLimits(tuple(joints))


def _delta(reader: _Reader, name: str, limits: JointLimits, common: dict) -> DeltaRobot:
    geometry = reader.child('geometry')
    inertia = reader.child('inertia')
    dims = DeltaGeometry(geometry.number('base_radius'), geometry.number('platform_radius'),
                         geometry.number('upper_arm'), geometry.number('forearm'),
                         geometry.number('tool_offset', low=0.0, low_open=False, default=0.0))
    if dims.platform_radius >= dims.base_radius:
        raise ConfigurationError(reader.file, 'geometry.platform_radius', dims.platform_radius,
                                 f'(0, base_radius = {dims.base_radius:g})')
    masses = DeltaInertia(
        inertia.number('upper_arm_mass'),
        inertia.number('upper_arm_com', high=dims.upper_arm, low_open=False),
        inertia.number('motor_inertia', low_open=False),
        inertia.number('forearm_mass', low_open=False),
        inertia.number('elbow_fraction', high=1.0, low_open=False),
        inertia.number('platform_mass'), inertia.number('payload_mass', low_open=False),
        inertia.number('tool_inertia'))
    yaw_axis = reader.flag('rotation_axis', default=True)
    if len(limits.joints) != (4 if yaw_axis else 3):
        raise ConfigurationError(reader.file, 'joints', list(limits.names),
                                 f'{4 if yaw_axis else 3} joints (3 arms'
                                 f'{" and the rotation axis" if yaw_axis else ""})')
    return DeltaRobot(name, dims, masses, limits, yaw_axis=yaw_axis, **common)


def _serial(reader: _Reader, name: str, limits: JointLimits, common: dict) -> SerialRobot:
    urdf = reader.text('urdf')
    candidates = [urdf] if os.path.isabs(urdf) else [
        os.path.join(os.path.dirname(os.path.abspath(reader.file)), urdf),
        os.path.join(os.path.dirname(config_dir()), 'urdf', urdf)]
    found = next((c for c in candidates if os.path.isfile(c)), None)
    if found is None:
        raise ConfigurationError(reader.file, 'urdf', urdf, f'an existing file, looked at '
                                 f'{candidates}')
    task = reader.raw('task', None)
    if task is not None and task not in TASKS:
        raise ConfigurationError(reader.file, 'task', task, f'one of {list(TASKS)}')
    rpy = reader.vector('tool_rpy', 3, default=None)
    ik = _Reader(reader.file, reader.raw('ik', {}), 'ik')
    settings = IKSettings(ik.number('tolerance', high=1e-3, default=IKSettings.tolerance),
                          int(ik.number('max_iterations', low=1, high=10000, low_open=False,
                                        default=IKSettings.max_iterations)),
                          ik.number('damping', low_open=False, default=IKSettings.damping))
    locked = reader.raw('locked', [])
    if not isinstance(locked, list) or not all(isinstance(n, str) for n in locked):
        raise ConfigurationError(reader.file, 'locked', locked, 'a list of joint names')
    import pinocchio as pin
    return SerialRobot(name, found, joints=limits.names, limits=limits, task=task,
                       tool_rotation=None if rpy is None else pin.rpy.rpyToMatrix(*rpy),
                       ik=settings, locked=locked, source=reader.file, **common)


def robot_file(spec: str) -> str:
    """Path of a robot configuration: a built-in name or a file path."""
    if spec in BUILTIN:
        return os.path.join(config_dir(), f'robot_{spec}.yaml')
    if not os.path.isfile(spec):
        raise ConfigurationError(spec, 'robot', spec,
                                 f'a built-in robot {list(BUILTIN)} or an existing YAML file')
    return spec


def load_robot(spec: str = DEFAULT_ROBOT) -> Robot:
    """Load a robot by built-in name (``delta``, ``scara``) or from a YAML file.

    Raises:
        ConfigurationError: The file is missing, malformed, or a value is out of range
            (the message names the file, key, value and allowed range).
    """
    path = os.path.abspath(robot_file(spec))
    document = read_yaml(path)
    reader = _Reader(path, document)
    if reader.raw('format') != FORMAT:
        raise ConfigurationError(path, 'format', reader.raw('format'), FORMAT)
    kind = reader.raw('type')
    limits = _joint_limits(reader)
    common = {'base_frame': reader.text('base_frame', 'base_link'),
              'tip_frame': reader.text('tip_frame', 'tool0'),
              'singularity_threshold': reader.number('singularity_threshold', high=1.0,
                                                     low_open=False),
              'home': reader.vector('home', len(limits.joints), default=None)}
    name = reader.text('name')
    if kind == 'delta':
        robot = _delta(reader, name, limits, common)
    elif kind == 'serial':
        robot = _serial(reader, name, limits, common)
    else:
        raise ConfigurationError(path, 'type', kind, "'delta' or 'serial'")
    bad = limits.first_outside(robot.home)
    if bad is not None:
        raise ConfigurationError(path, 'home' if 'home' in document else 'home (default)',
                                 robot.home.tolist(), bad)
    robot.reference_move = _reference_move(reader)
    robot.modes = _modes(reader)
    robot.config_file = path
    return robot


def _modes(reader: _Reader) -> tuple:
    """Read the optional ``modes``: at most one per axis (horizontal, vertical)."""
    entries = reader.raw('modes', [])
    if not isinstance(entries, list):
        raise ConfigurationError(reader.file, 'modes', entries,
                                 'a list of {axis, frequency, damping}')
    modes = []
    for index, entry in enumerate(entries):
        mode = _Reader(reader.file, entry, f'modes[{index}]')
        unknown = sorted(set(entry) - {'axis', 'frequency', 'damping'})
        if unknown:
            raise ConfigurationError(reader.file, mode.key(unknown[0]), entry[unknown[0]],
                                     'one of axis, frequency, damping')
        axis = mode.text('axis')
        if axis not in AXES:
            raise ConfigurationError(reader.file, mode.key('axis'), axis, str(list(AXES)))
        if any(m.axis == axis for m in modes):
            raise ConfigurationError(reader.file, mode.key('axis'), axis,
                                     'one mode per axis (this axis is given twice)')
        damping = mode.number('damping', high=0.99, low_open=False)
        modes.append(Mode(axis, mode.number('frequency', high=1000.0), damping))
    return tuple(modes)


def _reference_move(reader: _Reader) -> dict:
    """Read the robot's EAC-like demonstration move: start, goal [m, rad], height [m]."""
    move = reader.child('reference_move')
    return {'start': move.vector('start', 4).tolist(), 'goal': move.vector('goal', 4).tolist(),
            'height': move.number('height')}
