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
compiled kernels), four or five on a loaded machine. A stop in that time (``ros2 launch``
or ``bringup`` stopped at once) must end the node at once, with status 0: nothing exists
yet that a stop would have to take down (no context, no node, no open file), so ``run``'s
handler says so on stderr and exits. ``bringup`` starts the nodes with SIGINT and SIGTERM
blocked (a signal while the interpreter itself was starting killed it with status 1);
``run`` unblocks them once that handler is installed, and a signal that came meanwhile
reaches it then. (Python's own SIGINT handler raised a KeyboardInterrupt in the imports,
which Python drops when it is raised inside an import lock's weakref callback: the stop was
lost. Blocking the signals through the imports instead kept the stop waiting for them: on
a loaded machine the node stopped after ``bringup``'s 5 s.) ``run_node`` replaces the
handler with the node's own once the imports are done. ``faulthandler`` is on, so a crash
in native code leaves the Python stacks on stderr.
"""

import faulthandler
import importlib
import os
import signal
import sys

#: Module of every node, by its executable name.
NODES = {'planner_node': 'bspline_pnp.ros.planner_node',
         'simulator_node': 'bspline_pnp.ros.simulator_node',
         'recorder_node': 'bspline_pnp.ros.recorder_node'}
#: What stops a node (and what ``bringup`` blocks while it starts one).
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def run(name: str, argv=None) -> int:
    """Import the node's module and run its main; a stop signal meanwhile ends the process."""
    faulthandler.enable()

    def stop_while_starting(signum, frame):
        os.write(2, f'{name}: stopped by {signal.Signals(signum).name} while starting\n'
                 .encode())
        os._exit(0)

    for signum in STOP_SIGNALS:
        signal.signal(signum, stop_while_starting)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # blocked by bringup
    return importlib.import_module(NODES[name]).main(argv)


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
