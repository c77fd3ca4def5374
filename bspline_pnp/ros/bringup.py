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
configuration file, its namespace (``--namespace /cell1``) and the trajectory topic
(``--trajectory-topic``, a remap of ``joint_trajectory`` in both the planner and the
simulator), and supervises them. The first SIGINT or SIGTERM (or a node that stops)
stops them all at once with SIGINT, as ``ros2 launch`` does; further signals while they
stop are noted and ignored; a child still running after ``STOP_TIMEOUT`` gets SIGTERM,
and ``STOP_TIMEOUT`` later SIGKILL (launch's escalation). The exit status is 0 if each
stopped cleanly, else the first non-zero status. With ``--record`` the recorder starts
first and the planner offers its service once the simulator and the recorder subscribe
to its trajectory (``wait_for_subscribers`` 2); a recorder that stops (a full disk) is
reported and the planner and the simulator go on.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from typing import Optional, Sequence

from bspline_pnp.ros.entry import STOP_SIGNALS

#: Executable names of the motion nodes bring-up starts (through ``bspline_pnp.ros.entry``,
#: which ends a node stopped while it still imports).
NODES = ('planner_node', 'simulator_node')
ENTRY = 'bspline_pnp.ros.entry'
RECORDER = 'recorder_node'
STOP_TIMEOUT = 5.0
#: Exit statuses that mean "stopped cleanly by our signal".
CLEAN = (0, -signal.SIGINT, -signal.SIGTERM)


def ros_arguments(config: Optional[str], namespace: str = '',
                  trajectory_topic: Optional[str] = None, parameters: Sequence[str] = ()
                  ) -> list:
    """``--ros-args`` of a node: its config file, parameters, namespace and remap."""
    args = []
    if config:
        args += ['-p', f'config_file:={config}']
    for parameter in parameters:
        args += ['-p', parameter]
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    if trajectory_topic:
        args += ['-r', f'joint_trajectory:={trajectory_topic}']
    return ['--ros-args', *args] if args else []


def _spawn(command: list) -> subprocess.Popen:
    """Start a node with SIGINT and SIGTERM blocked, until its entry point takes them.

    A signal that came while the child's interpreter was still starting (its site module,
    before any Python handler) killed it with "Fatal Python error" and status 1; blocked, it
    waits, and ``entry.run`` receives it as a stop.
    """
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        return subprocess.Popen(command)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _stop(children, echo) -> int:
    """Stop every child at once (SIGINT, then SIGTERM, then SIGKILL); return the status."""
    status = 0
    for _, child in children:
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    for escalation in (signal.SIGTERM, signal.SIGKILL):
        deadline = time.monotonic() + STOP_TIMEOUT
        while any(c.poll() is None for _, c in children) and time.monotonic() < deadline:
            time.sleep(0.02)
        for name, child in children:
            if child.poll() is None:
                echo(f'bringup: {name} did not stop in {STOP_TIMEOUT:g} s; sending '
                     f'{signal.Signals(escalation).name}')
                child.send_signal(escalation)
                status = status or 1
    for name, child in children:
        code = child.wait()
        echo(f'bringup: {name} exited with status {code}')
        if code not in CLEAN and status == 0:
            status = code if code > 0 else 1
    return status


def _supervise(children, stopping: list, echo, record: Optional[str]) -> None:
    """Return at a signal or when a motion node stops; a stopped recorder is only reported."""
    reported = set()
    while not stopping:
        for name, child in children:
            code = child.poll()
            if code is None or name in reported:
                continue
            if name != RECORDER:
                return
            reported.add(name)
            echo(f'bringup: {RECORDER} exited with status {code}; the planner and the '
                 f'simulator keep running; the bag in {record} keeps what was written')
        time.sleep(0.05)


def bringup(planner_config: Optional[str] = None, simulator_config: Optional[str] = None,
            record: Optional[str] = None, echo=print, namespace: str = '',
            trajectory_topic: Optional[str] = None, stopping: Optional[list] = None,
            simulator: bool = True) -> int:
    """Start the nodes and supervise them until a signal or a node stops.

    Args:
        planner_config: Planner file for the planner node (default: the package's).
        simulator_config: Simulator file for the simulator node (default: the package's).
        record: Bag folder for the recorder node, or None for no recording.
        echo: Where progress lines go.
        namespace: Namespace of every node ('' or '/cell1').
        trajectory_topic: Where the planner publishes and the simulator listens (a remap
            of ``joint_trajectory``), or None.
        stopping: The list where the caller has noted stop signals since its start (the
            command line, before its imports), or None.
        simulator: Whether to start the simulator; False beside the robot's own driver,
            which publishes joint_states and executes the trajectory topic.

    Returns:
        The exit status: 0 when every node stopped cleanly.
    """
    stopping = [] if stopping is None else stopping

    def note(signum, frame):
        stopping.append(signum)

    previous = {s: signal.signal(s, note) for s in (signal.SIGINT, signal.SIGTERM)}
    children = []
    try:
        configs = {'planner_node': planner_config, 'simulator_node': simulator_config}
        # The planner serves only once the simulator (and the recorder) subscribe to its
        # trajectory: a plan sent before would be executed (recorded) by nobody.
        extra = {'planner_node': [f'wait_for_subscribers:={2 if record else 1}']}
        commands = []
        if record:  # first, so that its subscriptions exist before the publishers
            from bspline_pnp.ros.recorder_node import DEFAULT_TOPICS
            topics = [trajectory_topic if t == 'joint_trajectory' and trajectory_topic else t
                      for t in DEFAULT_TOPICS]
            commands.append((RECORDER, [
                sys.executable, '-m', ENTRY, RECORDER, '--out', record, '--topics', *topics,
                *ros_arguments(None, namespace)]))
        commands += [(name, [sys.executable, '-m', ENTRY, name, *ros_arguments(
            configs[name], namespace, trajectory_topic, extra.get(name, ()))])
            for name in NODES if simulator or name != 'simulator_node']
        for name, command in commands:
            if stopping:
                break
            child = _spawn(command)
            children.append((name, child))
            echo(f'bringup: started {name} (pid {child.pid})')
        _supervise(children, stopping, echo, record)
        return _stop(children, echo)
    finally:
        # After a stop by signal, later signals are ignored until the process exits (one
        # arriving after a restored default handler would kill it with the wrong status).
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if stopping else handler)
