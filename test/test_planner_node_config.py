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

"""The planner node refuses to start on bad configuration, naming the file and the key."""

import pathlib

from bspline_pnp.robots.config import load_robot
import pytest
from ros_helpers import start_node, stop_node

pytestmark = pytest.mark.ros

DELTA = pathlib.Path(load_robot('delta').config_file).read_text()
TOOL_JOINT = ('  - {name: tool_rotation, position: [-6.3, 6.3], velocity: 30.0, '
              'acceleration: 600.0,\n     jerk: null, torque: 3.0}\n')


def _planner_file(tmp_path, robot_text=None, extra=''):
    lines = ['planner_node:', '  ros__parameters:']
    if robot_text is not None:
        robot = tmp_path / 'robot.yaml'
        robot.write_text(robot_text)
        lines.append(f'    robot: {robot}')
    path = tmp_path / 'planner.yaml'
    path.write_text('\n'.join(lines) + '\n' + extra)
    return str(path), str(tmp_path / 'robot.yaml')


CASES = [
    ('a joint missing from the limits', DELTA.replace(TOOL_JOINT, ''), '', 'joints'),
    ('a negative limit', DELTA.replace('velocity: 20.0', 'velocity: -20.0', 1), '',
     'joints[0].velocity'),
    ('an unknown robot type', DELTA.replace('type: delta', 'type: hexapod'), '', 'type'),
    ('malformed robot YAML', DELTA.replace('joints:\n', 'joints: [\n', 1), '', '<yaml>'),
    ('a planner value out of range', None, '    eta: 1.5\n', 'eta'),
    ('an unknown planner key', None, '    speed: 3.0\n', 'speed'),
    ('malformed planner YAML', None, '    eta: [0.5\n', '<yaml>'),
]


@pytest.mark.parametrize('label, robot_text, extra, key', CASES, ids=[c[0] for c in CASES])
def test_node_refuses_to_start_naming_the_file_and_key(tmp_path, label, robot_text, extra,
                                                       key):
    if robot_text is not None:
        assert robot_text != DELTA, label
    planner_file, robot_file = _planner_file(tmp_path, robot_text, extra)
    process = start_node('bspline_pnp.ros.planner_node', '-p', f'config_file:={planner_file}')
    try:
        process.wait(timeout=60)
    finally:
        code, _, err = stop_node(process)
    assert code == 1, err
    named = robot_file if robot_text is not None else planner_file
    assert 'configuration error' in err and named in err and f'{key} = ' in err, err


def test_a_command_line_override_out_of_range_is_refused(tmp_path):
    process = start_node('bspline_pnp.ros.planner_node', '-p', 'eta:=1.5')
    try:
        process.wait(timeout=60)
    finally:
        code, _, err = stop_node(process)
    assert code == 1 and '<ros parameters>: eta = ' in err, err


def test_transient_local_needs_absolute_stamps(tmp_path):
    planner_file, _ = _planner_file(tmp_path, extra='    durability: transient_local\n')
    process = start_node('bspline_pnp.ros.planner_node', '-p', f'config_file:={planner_file}')
    try:
        process.wait(timeout=60)
    finally:
        code, _, err = stop_node(process)
    assert code == 1 and 'stamp_policy' in err, err
