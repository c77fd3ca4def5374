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

"""Bring-up without ``ros2 launch``: the package's nodes as child processes.

``bspline-pnp bringup`` starts what ``launch/pick_place.launch.py`` starts on a full ROS
install (the planner, the simulator and, optionally, the recorder), passes each its
configuration file, forwards SIGINT and
SIGTERM to all of them, and exits when they have all stopped: with status 0 if each
stopped cleanly, else the first non-zero status. If one node dies, the others are stopped.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from typing import Optional

#: (executable name, module) of every node that bring-up starts.
NODES = (('planner_node', 'bspline_pnp.ros.planner_node'),
         ('simulator_node', 'bspline_pnp.ros.simulator_node'))
STOP_TIMEOUT = 10.0


def _command(module: str, config: Optional[str]) -> list:
    command = [sys.executable, '-m', module]
    if config:
        command += ['--ros-args', '-p', f'config_file:={config}']
    return command


def bringup(planner_config: Optional[str] = None, simulator_config: Optional[str] = None,
            record: Optional[str] = None, echo=print) -> int:
    """Start the nodes and supervise them until a signal or a node stops.

    Args:
        planner_config: Planner file for the planner node (default: the package's).
        simulator_config: Simulator file for the simulator node (default: the package's).
        record: Bag folder for the recorder node, or None for no recording.
        echo: Where progress lines go.

    Returns:
        The exit status: 0 when every node stopped cleanly.
    """
    children = []
    configs = {'planner_node': planner_config, 'simulator_node': simulator_config}
    commands = [(name, _command(module, configs[name])) for name, module in NODES]
    if record:
        commands.append(('recorder_node', [sys.executable, '-m', 'bspline_pnp.ros.recorder_node',
                                           '--out', record]))
    for name, command in commands:
        child = subprocess.Popen(command)
        children.append((name, child))
        echo(f'bringup: started {name} (pid {child.pid})')
    stopping = []

    def stop(signum, frame):
        stopping.append(signum)

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not stopping and all(child.poll() is None for _, child in children):
            time.sleep(0.05)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    for name, child in children:
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    status = 0
    for name, child in children:
        try:
            code = child.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            child.kill()
            code = child.wait()
        echo(f'bringup: {name} exited with status {code}')
        if code not in (0, -signal.SIGINT) and status == 0:
            status = code if code > 0 else 1
    return status
