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

"""Parameter files in the layout ROS users write: one file for a whole cell."""

from bspline_pnp.common.errors import ConfigurationError
from bspline_pnp.ros import planner_settings
from bspline_pnp.ros.node_parameters import sibling_parameters
from bspline_pnp.simulation import settings as simulator_settings
import pytest

CELL = """\
/**:
  ros__parameters:
    use_sim_time: false
    v_max: 2.5
    real_time_factor: 1.0
/cell1/planner_node:
  ros__parameters:
    v_max: 3
    dwell: 0.2
cell2:
  planner_node:
    ros__parameters:
      v_max: 1.5
  simulator_node:
    ros__parameters:
      residual_window: 0.3
/**/simulator_node:
  ros__parameters:
    residual_window: 0.4
qos_overrides_only:
  ros__parameters:
    qos_overrides:
      /joint_states:
        subscription:
          depth: 5
"""


def _planner(path, namespace):
    return planner_settings.load_values(
        str(path), namespace, sibling_parameters(planner_settings.PARAMETERS))


def _simulator(path, namespace):
    return simulator_settings.load_values(
        str(path), namespace, sibling_parameters(simulator_settings.PARAMETERS))


def test_one_file_configures_every_node_of_every_cell(tmp_path):
    path = tmp_path / 'cell.yaml'
    path.write_text(CELL)
    default = planner_settings.load_values()
    # the shared section, then the node's own (an integer where a double is meant)
    cell1 = _planner(path, '/cell1')
    assert cell1['v_max'] == 3.0 and isinstance(cell1['v_max'], float)
    assert cell1['dwell'] == 0.2
    cell2 = _planner(path, '/cell2')  # nested namespace mappings
    assert cell2['v_max'] == 1.5 and cell2['dwell'] == default['dwell']
    assert _planner(path, '/')['v_max'] == 2.5  # only the shared section
    # a pattern section, then the fully qualified one overrides it
    assert _simulator(path, '/cell1')['residual_window'] == 0.4
    assert _simulator(path, '/cell2')['residual_window'] == 0.3
    assert _simulator(path, '/cell2')['real_time_factor'] == 1.0


def test_a_plain_node_name_applies_in_any_namespace(tmp_path):
    path = tmp_path / 'planner.yaml'
    path.write_text('planner_node:\n  ros__parameters:\n    dwell: 0.3\n')
    assert _planner(path, '/line4/cell7')['dwell'] == 0.3


@pytest.mark.parametrize('text, key, reason', [
    ('/cell1/planner_node:\n  ros__parameters:\n    dwel: 0.2\n',
     '/cell1/planner_node.ros__parameters.dwel', 'a parameter of planner_node'),
    ('/**:\n  ros__parameters:\n    speed: 1.0\n', '/**.ros__parameters.speed',
     'a parameter of planner_node'),
    ('/cell9/planner_node:\n  ros__parameters:\n    dwell: 0.2\n', '<node sections>',
     'a section for /cell1/planner_node'),
    ('/cell1/planner_node:\n  parameters:\n    dwell: 0.2\n',
     '/cell1/planner_node/parameters/dwell',
     'a mapping of node names'),
    ('/cell1/planner_node:\n  ros__parameters:\n    dwell: 99.0\n', 'dwell', '60'),
    ('/cell1/planner_node:\n  ros__parameters:\n    dwell: 0.2\n  extra: 1\n',
     '/cell1/planner_node.extra', 'only ros__parameters'),
])
def test_a_bad_file_is_refused_in_one_line_naming_file_key_and_reason(
        tmp_path, text, key, reason):
    path = tmp_path / 'bad.yaml'
    path.write_text(text + ''.join(f'/other{k}/node:\n  ros__parameters:\n    value: {k}\n'
                                   for k in range(50)))
    with pytest.raises(ConfigurationError) as error:
        _planner(path, '/cell1')
    message = str(error.value)
    assert '\n' not in message and len(message) < 1000, message
    assert message.startswith(str(path)) and f'{key} = ' in message and reason in message, \
        message


def test_another_nodes_parameter_is_refused_where_the_section_names_this_node(tmp_path):
    # In a shared section it is left to the node it belongs to (the first test); in the
    # planner's own section it is a mistake.
    path = tmp_path / 'cell.yaml'
    path.write_text('planner_node:\n  ros__parameters:\n    real_time_factor: 1.0\n')
    with pytest.raises(ConfigurationError, match='real_time_factor = '):
        _planner(path, '/')
