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
import os
import signal
import sys
import threading
import time
from typing import Callable, Optional, Sequence

from bspline_pnp.common.errors import BsplinePnpError, ConfigurationError
from bspline_pnp.common.parameters import ParameterSpec
from bspline_pnp.ros.conversions import parameter_descriptor
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

OVERRIDES = '<ros parameters>'
#: Parameters every rclpy node may be given besides its own (``-p`` or a params file).
STANDARD_PARAMETERS = ('use_sim_time', 'start_type_description_service')
#: Longest wait of one executor turn [s]: how soon a stop signal is acted on.
SPIN_TIMEOUT = 0.1
#: Longest a node may take to stop after a stop signal [s] (its last callback and the
#: clean-up); then it prints where it waits and exits anyway (a bring-up escalates to
#: SIGTERM after 10 s, which a stopping node ignores).
STOP_DEADLINE = 8.0
#: Longest a stopping node waits for its subscribers to acknowledge what it published [s]:
#: a reliable message still being repaired when its publisher goes is lost to a recorder.
#: Fast DDS readers acknowledge when the writer's heartbeat asks (every 3 s by default).
ACK_DEADLINE = 3.5


def _watch_clean_up(name: str) -> threading.Event:
    """Start a watchdog over the clean-up after a stop; set the event it returns when done.

    The middleware's clean-up (destroying the node, shutting the context down) was seen
    to hang now and then in the simulator under load; a node told to stop must stop.
    """
    done = threading.Event()

    def watch():
        if not done.wait(STOP_DEADLINE):
            print(f'{name}: the stop did not finish in {STOP_DEADLINE:g} s; exiting anyway. '
                  'Where it waits:', file=sys.stderr, flush=True)
            faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
            sys.stderr.flush()
            os._exit(0)
    threading.Thread(target=watch, daemon=True).start()
    return done


def unacknowledged(node: Node, deadline: float = ACK_DEADLINE) -> list:
    """Wait until every subscriber has acknowledged the node's reliable messages.

    Returns:
        The topics whose messages some subscriber had not acknowledged within ``deadline``
        seconds in all (a subscriber that died without leaving the graph never does).
    """
    end = time.monotonic() + deadline
    late = []
    for publisher in list(node.publishers):
        if publisher.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
            continue
        left = max(0.0, end - time.monotonic())
        try:
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                late.append(publisher.topic_name)
        except Exception:  # noqa: B902 - a context already shut down: nothing to wait for
            break
    return late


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


def check_overrides(node: Node, specs: Sequence[ParameterSpec]) -> None:
    """Refuse ``-p`` or params-file overrides of parameters this node does not have.

    rclpy ignores an override of an undeclared parameter, so a typo (``vmax`` for
    ``v_max``) would silently leave the default in place.

    Raises:
        ConfigurationError: Naming the unknown parameter and the closest known names.
    """
    known = {spec.name for spec in specs} | {'config_file', *STANDARD_PARAMETERS}
    # rclpy keeps the overrides of the command line and params files here (no public
    # accessor); each is applied when its parameter is declared.
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    for name in sorted(overrides):
        if name in known or name.startswith('qos_overrides.'):
            continue
        close = difflib.get_close_matches(name, sorted(known), n=3)
        hint = f' (did you mean {", ".join(close)}?)' if close else ''
        raise ConfigurationError(OVERRIDES, name, overrides[name].value,
                                 f'a parameter of {node.get_name()}{hint}; known: '
                                 f'{sorted(known)}')


def configure(node: Node, specs: Sequence[ParameterSpec], load: Callable, build: Callable,
              default_name: str):
    """Read the config_file parameter's file, declare the parameters, build the settings.

    Returns:
        (settings, source): what ``build(values, source)`` made, and where the values came
        from (the file, or ``<ros parameters>`` when command-line overrides changed any).
    """
    config_file = declare_config_file(node)
    check_overrides(node, specs)
    values = load(config_file or None)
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


def run_node(factory: Callable[[], Node], name: str, args=None,
             stops: Optional[list] = None) -> int:
    """Create a node and spin it until SIGINT or SIGTERM; exit status 1 if it cannot start.

    rclpy's own signal handler shuts the context down at once, while a timer callback may
    still be publishing (which then raises); here a signal only sets a flag, the executor
    finishes the callback it is in, and the node is destroyed before the context is shut
    down, so a stop by signal is always clean (status 0, no traceback). A second signal
    while stopping changes nothing. ``stops`` are the signals noted before (``entry``):
    with any, the node is not started at all.
    """
    stop = stops if stops is not None else []
    watched = []  # the watchdog over the stop, started by the first stop signal

    def note(signum, frame):
        stop.append(signum)
        if not watched:
            watched.append(_watch_clean_up(name))

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    if stop:
        return 0
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except BsplinePnpError as error:
        print(f'{name}: configuration error: {error}', file=sys.stderr)
        return 1
    except ExternalShutdownException:
        pass
    except Exception as error:  # noqa: B902 - a start-up failure is one line, not a trace
        if stop:  # a signal arrived while the node was being built
            return 0
        print(f'{name}: could not start: {type(error).__name__}: {error}', file=sys.stderr)
        return 1
    finally:
        for signum in previous:
            signal.signal(signum, signal.SIG_IGN)
        if node is not None:
            late = unacknowledged(node) if rclpy.ok() else []
            if late:
                print(f'{name}: stopped with messages on {", ".join(late)} not acknowledged '
                      f'by every subscriber within {ACK_DEADLINE:g} s', file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
        for event in watched:
            event.set()
        for signum, handler in previous.items():  # after a stop, later signals stay ignored
            signal.signal(signum, signal.SIG_IGN if stop else handler)
    return 0
