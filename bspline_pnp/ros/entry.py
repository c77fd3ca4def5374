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

"""Entry points of the nodes (console scripts and ``python -m bspline_pnp.ros.entry NODE``).

Importing a node module takes a second or more (rclpy, NumPy, SciPy, Pinocchio, the
compiled kernels). A stop in that time (``ros2 launch`` or ``bringup`` stopped at once)
must still stop the node, with status 0. ``bringup`` starts the nodes with SIGINT and
SIGTERM blocked (a signal while the interpreter itself was starting killed it with status
1), ``run`` blocks them too when started otherwise, and they stay blocked through the
imports: ``run_node`` unblocks them once the node's handlers are installed, which then take
a signal that came meanwhile. (Unblocked, a SIGINT in the imports was a KeyboardInterrupt
that could be raised inside an import lock's weakref callback, where Python drops it: the
stop was lost and the node started.) ``faulthandler`` is on, so a crash in native code
leaves the Python stacks on stderr.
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
    """Import the node's module and run its main; a stop signal meanwhile is a stop."""
    faulthandler.enable()
    # blocked until the node's handlers are installed (run_node unblocks them)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        return importlib.import_module(NODES[name]).main(argv)
    except KeyboardInterrupt:  # a SIGINT while main runs without run_node's handlers
        return 0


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
