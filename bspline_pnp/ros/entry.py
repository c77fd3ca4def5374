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

"""Entry points of the nodes: SIGINT and SIGTERM are caught before the heavy imports.

Importing a node module takes a second or more (rclpy, NumPy, SciPy, Pinocchio, the
compiled kernels). A stop signal in that time (``ros2 launch`` or ``bringup`` shut down
at once) would otherwise end the process with a KeyboardInterrupt traceback or a
SIGTERM status. Here a signal is only noted; the node's ``main`` sees it and exits 0
without starting. ``python -m bspline_pnp.ros.entry NODE [ARGS]`` does the same for a
node by its executable name (what ``bringup`` runs). ``faulthandler`` is on, so a crash in
native code leaves the Python stacks on stderr.
"""

import faulthandler
import importlib
import signal
import sys

#: Module of every node, by its executable name.
NODES = {'planner_node': 'bspline_pnp.ros.planner_node',
         'simulator_node': 'bspline_pnp.ros.simulator_node',
         'recorder_node': 'bspline_pnp.ros.recorder_node'}


def run(name: str, argv=None) -> int:
    """Note stop signals, import the node's module, and run its main with them."""
    # A crash in native code (the middleware) prints the Python stacks on stderr
    # instead of ending the process silently.
    faulthandler.enable()
    stops = []

    def note(signum, frame):
        stops.append(signum)

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, note)
    module = importlib.import_module(NODES[name])
    return module.main(argv, stops=stops)


def planner_node() -> int:
    """Run the planner node (console script ``planner_node``)."""
    return run('planner_node')


def simulator_node() -> int:
    """Run the simulator node (console script ``simulator_node``)."""
    return run('simulator_node')


def recorder_node() -> int:
    """Run the recorder node (console script ``recorder_node``)."""
    return run('recorder_node')


if __name__ == '__main__':
    if len(sys.argv) < 2 or sys.argv[1] not in NODES:
        print(f'usage: python -m bspline_pnp.ros.entry {{{",".join(NODES)}}} [ARGS]',
              file=sys.stderr)
        sys.exit(2)
    sys.exit(run(sys.argv[1], sys.argv[2:]))
