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

"""Node plumbing shared by the package's nodes: parameters from checked files, and main()."""

from __future__ import annotations

import sys
from typing import Callable, Sequence

from bspline_pnp.common.errors import ConfigurationError
from bspline_pnp.common.parameters import ParameterSpec
from bspline_pnp.ros.conversions import parameter_descriptor
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

OVERRIDES = '<ros parameters>'


def declare_config_file(node: Node) -> str:
    """Declare the read-only ``config_file`` parameter and return its value."""
    return node.declare_parameter('config_file', '', ParameterDescriptor(
        description='parameter file (ROS parameter-file layout); empty: the package default',
        read_only=True)).value


def declare_parameters(node: Node, specs: Sequence[ParameterSpec], values: dict) -> bool:
    """Declare every parameter with its file value as default; apply ROS overrides to values.

    Returns:
        Whether ``--ros-args -p`` or ``--params-file`` changed any value.

    Raises:
        ConfigurationError: An override of the wrong type or out of the declared range.
    """
    overridden = False
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, values[spec.name],
                                           parameter_descriptor(spec)).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise ConfigurationError(OVERRIDES, spec.name, str(error), spec.allowed) from None
        if spec.kind == 'double_array':
            value = list(value)
        if value != values[spec.name]:
            values[spec.name] = value
            overridden = True
    return overridden


def configure(node: Node, specs: Sequence[ParameterSpec], load: Callable, build: Callable,
              default_name: str):
    """Read the config_file parameter's file, declare the parameters, build the settings.

    Returns:
        (settings, source): what ``build(values, source)`` made, and where the values came
        from (the file, or ``<ros parameters>`` when command-line overrides changed any).
    """
    config_file = declare_config_file(node)
    values = load(config_file or None)
    source = config_file or f'{default_name} (package default)'
    settings = build(values, source)
    if declare_parameters(node, specs, values):
        source = OVERRIDES
        settings = build(values, source)
    return settings, source


def run_node(factory: Callable[[], Node], name: str, args=None) -> int:
    """Create a node and spin it until shutdown; exit status 1 on a configuration error."""
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        rclpy.spin(node)
    except ConfigurationError as error:
        print(f'{name}: configuration error: {error}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
