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

import difflib
import faulthandler
import signal
import sys
from typing import Callable, Sequence

from bspline_pnp.common.errors import BsplinePnpError, ConfigurationError
from bspline_pnp.common.parameters import ParameterSpec, STANDARD_PARAMETERS
from bspline_pnp.ros.conversions import parameter_descriptor
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

OVERRIDES = '<ros parameters>'
#: Longest wait of one executor turn [s]: how soon a stop signal is acted on.
SPIN_TIMEOUT = 0.1
#: Longest a node may take to stop after a stop signal [s]; then the stacks of every thread
#: go to stderr and the process exits with status 1 (``ros2 launch`` escalates to SIGTERM
#: 5 s after its SIGINT).
STOP_DEADLINE = 4.0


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
    _widen_integer_overrides(node, specs)
    for spec in specs:
        default = values[spec.name]
        if spec.kind == 'double_array' and not default:
            # An empty list declares a byte array (rclpy infers the type from the value)
            # and refuses `-p home:=[0.5, 0.5, 0.5, 0.0]`: declared by type instead, it
            # stays unset unless given (and then means the file's empty default).
            default = Parameter.Type.DOUBLE_ARRAY
        try:
            value = node.declare_parameter(spec.name, default,
                                           parameter_descriptor(spec)).value
            if value is None:
                value = values[spec.name]
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise ConfigurationError(OVERRIDES, spec.name, str(error), spec.allowed) from None
        if spec.kind == 'double_array':
            value = list(value)
        if value != values[spec.name]:
            values[spec.name] = value
            overridden = True
    return overridden


def _widen_integer_overrides(node: Node, specs: Sequence[ParameterSpec]) -> None:
    """Take ``-p v_max:=3`` (an integer) for a double, as ROS users write it.

    rclpy types an override by how it is written (3 is an integer, [1, 2] an integer
    array) and refuses it for a parameter declared as a double; the value is the same.
    """
    overrides = getattr(node, '_parameter_overrides', None)
    if not overrides:
        return
    for spec in specs:
        given = overrides.get(spec.name)
        if given is None:
            continue
        if spec.kind == 'double' and given.type_ == Parameter.Type.INTEGER:
            overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE,
                                             float(given.value))
        elif spec.kind == 'double_array' and given.type_ == Parameter.Type.INTEGER_ARRAY:
            overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                             [float(v) for v in given.value])


def check_overrides(node: Node, specs: Sequence[ParameterSpec]) -> None:
    """Refuse ``-p`` or params-file overrides of parameters this node does not have.

    rclpy ignores an override of an undeclared parameter, so a typo (``vmax`` for
    ``v_max``) would silently leave the default in place.

    Raises:
        ConfigurationError: Naming the unknown parameter and the closest known names.
    """
    known = {spec.name for spec in specs} | {'config_file', *STANDARD_PARAMETERS}
    siblings = sibling_parameters(specs)
    # rclpy keeps the overrides of the command line and params files here (no public
    # accessor); each is applied when its parameter is declared.
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    for name in sorted(overrides):
        if name in known or name.startswith('qos_overrides.'):
            continue
        if name in siblings:  # a shared section (/**) of a file for the whole cell
            node.get_logger().warning(f'parameter {name} is not one of {node.get_name()}: '
                                      'another bspline_pnp node has it, it is left to that')
            continue
        close = difflib.get_close_matches(name, sorted(known), n=3)
        hint = f' (did you mean {", ".join(close)}?)' if close else ''
        raise ConfigurationError(OVERRIDES, name, overrides[name].value,
                                 f'a parameter of {node.get_name()}{hint}; known: '
                                 f'{sorted(known)}')


def sibling_parameters(specs: Sequence[ParameterSpec]) -> set:
    """Names of the package's other nodes' parameters (not in ``specs``)."""
    from bspline_pnp.ros.planner_settings import PARAMETERS as planner
    from bspline_pnp.simulation.settings import PARAMETERS as simulator
    return {spec.name for spec in (*planner, *simulator)} - {spec.name for spec in specs}


def configure(node: Node, specs: Sequence[ParameterSpec], load: Callable, build: Callable,
              default_name: str):
    """Read the config_file parameter's file, declare the parameters, build the settings.

    Returns:
        (settings, source): what ``build(values, source)`` made, and where the values came
        from (the file, or ``<ros parameters>`` when command-line overrides changed any).
    """
    config_file = declare_config_file(node)
    check_overrides(node, specs)
    values = load(config_file or None, node.get_namespace(), sibling_parameters(specs))
    source = config_file or f'{default_name} (package default)'
    settings = build(values, source)
    if declare_parameters(node, specs, values):
        source = OVERRIDES
        settings = build(values, source)
    return settings, source


def updated_values(values: dict, parameters, specs: dict) -> dict:
    """Return a copy of ``values`` with a set_parameters call's own parameters applied."""
    out = dict(values)
    for parameter in parameters:
        spec = specs.get(parameter.name)
        if spec is not None:
            out[parameter.name] = (list(parameter.value) if spec.kind == 'double_array'
                                   else parameter.value)
    return out


def apply_or_refuse(apply: Callable[[], None]) -> SetParametersResult:
    """Run ``apply()``; any error refuses the change with its reason (never stops the node)."""
    try:
        apply()
    except BsplinePnpError as error:
        return SetParametersResult(successful=False, reason=str(error))
    except Exception as error:  # noqa: B902 - no parameter may stop the node
        return SetParametersResult(successful=False, reason=f'{type(error).__name__}: {error}')
    return SetParametersResult(successful=True)


def run_node(factory: Callable[[], Node], name: str, args=None) -> int:
    """Create a node and spin it until SIGINT or SIGTERM; exit status 1 if it cannot start.

    A stop signal only sets a flag: the executor finishes the callback it is in, the
    node's ``on_stop(executor)`` runs if it has one (what was accepted before the stop is
    finished there), and the node is destroyed before the context is shut down, so a
    timer never publishes into a shut-down context. Should the stop not finish within
    ``STOP_DEADLINE``, faulthandler prints every thread's stack and exits with status 1.
    """
    stopping = []

    def note(signum, frame):
        if not stopping:
            faulthandler.dump_traceback_later(STOP_DEADLINE, exit=True)
        stopping.append(signum)

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stopping:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
        on_stop = getattr(node, 'on_stop', None)
        if on_stop is not None:
            on_stop(executor)
    except ExternalShutdownException:
        pass
    except BsplinePnpError as error:
        print(f'{name}: configuration error: {error}', file=sys.stderr)
        return 1
    except Exception as error:  # noqa: B902 - a start-up failure is one line, not a trace
        print(f'{name}: could not start: {type(error).__name__}: {error}', file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
        # After a stop, later signals are ignored: the interpreter's finalization puts the
        # default handlers back, and one arriving then would end the process by signal.
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if stopping else handler)
    return 0
