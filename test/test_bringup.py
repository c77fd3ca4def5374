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

"""`bspline-pnp bringup` and `bspline-pnp call`: the nodes as processes, and the client."""

import json
import math
import signal
import subprocess
import sys
import time

from bspline_pnp.ros.conversions import is_report, SIMULATOR_DIAGNOSTIC, STATUS_NAME
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
import rclpy
from ros_helpers import check_trajectory_contract, planner_has_state, ROOT, spin_until, \
    start_process, stop_node
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _bringup():
    return start_process([sys.executable, '-m', 'bspline_pnp.tools.cli', 'bringup'])


def _call_when_up(*args):
    deadline = time.monotonic() + 60
    while True:
        out = _cli('call', *args, '--timeout', '10', '--json')
        if out.returncode != 3 or time.monotonic() > deadline:
            return out


def _bringup_cell(*args):
    return start_process([sys.executable, '-m', 'bspline_pnp.tools.cli', 'bringup', *args])


class Listener:
    """Collects the simulator's reports and the trajectories on one topic."""

    def __init__(self, trajectory_topic):
        rclpy.init()
        self.node = rclpy.create_node('bringup_test')
        self.reports, self.trajectories, self.status_reports = [], [], []
        self.statuses = set()  # (name, hardware_id) of every report heard on /diagnostics
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_reports, 100)
        self.subscription = self.node.create_subscription(
            JointTrajectory, trajectory_topic, self.trajectories.append, 100)

    def _on_reports(self, message):
        self.reports.extend(s for s in message.status if is_report(s, SIMULATOR_DIAGNOSTIC))
        self.status_reports.extend(s for s in message.status if is_report(s, STATUS_NAME))
        self.statuses.update((s.name, s.hardware_id) for s in message.status)

    def wait_for_planners(self, count=1, states='/joint_states'):
        """Wait until planners' trajectory publishers have matched ours and a robot state came.

        Volatile topics: a plan sent before the match would not reach us, and a planner
        without a joint state plans blind (so its own status must say it has one).
        """
        assert spin_until(self.node, lambda: self.subscription.get_publisher_count() >= count,
                          60.0)
        cell = states.rsplit('/', 1)[0]
        # The move reports are volatile: hear the simulator on /diagnostics before any move.
        simulator = cell + '/simulator_node: status'
        assert spin_until(self.node, lambda: simulator in self.names(), 60.0), self.statuses
        assert spin_until(self.node, lambda: planner_has_state(
            self.status_reports, cell + '/planner_node'), 60.0), self.statuses

    def names(self):
        return {name for name, _ in self.statuses}

    def moves(self, node):
        return [s for s in self.reports if {kv.key: kv.value for kv in s.values}.get('node')
                == node]

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown()


GOALS = [('0.3', '0.1', '-0.8', '3.0'), ('-0.3', '-0.1', '-0.8', '-3.0'),
         ('0.2', '0.2', '-0.85', '-2.5')]


# Realtime: each move must be executed within the path tolerance on the wall clock. Beside
# a second worker (fresh-clone CI on 2 cores), the second move was once aborted mid-way
# (arm_3 0.126 off its path at 0.156 s of 0.210 s): a starved simulator.
@pytest.mark.realtime
@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM])
def test_a_newcomer_calls_three_goals_and_the_simulator_executes_each(stop_signal):
    # The README's path: bring-up, then `bspline-pnp call --goal ...` three times, each
    # from where the robot is (the second turns the tool across pi: the third starts from
    # the tool joint's unwrapped angle, 3.28 rad, not from -3.0).
    process = _bringup_cell()
    listener = Listener('/joint_trajectory')
    try:
        listener.wait_for_planners()
        for k, goal in enumerate(GOALS):
            out = _call_when_up('--goal', *goal) if k == 0 else _cli(
                'call', '--goal', *goal, '--timeout', '10', '--json')
            assert out.returncode == 0, out.stdout + out.stderr
            data = json.loads(out.stdout)
            assert data['status'] == 'executed' and data['execution'].startswith('executed')
            assert data['start_source'] == 'robot state'
            assert data['binding_limit']
        far = _cli('call', '--start', '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8',
                   '--json')
        assert far.returncode == 1
        refused = json.loads(far.stdout)
        assert refused['error'] == 'InvalidRequestError'
        assert 'start distance from the robot state' in refused['reason']
        bad = _cli('call', '--goal', '0', '0', '-1.5', '--json')
        assert bad.returncode == 1 and json.loads(bad.stdout)['error'] == 'UnreachableError'
        assert spin_until(listener.node, lambda: len(listener.moves('/simulator_node')) >= 3,
                          30.0)
        levels = [s.level for s in listener.reports]
        assert DiagnosticStatus.ERROR not in levels, [s.message for s in listener.reports]
        assert len(listener.trajectories) == 3
        tool = [t.points[0].positions[3] for t in listener.trajectories]
        assert tool[2] == pytest.approx(3.0 + (2 * math.pi - 6.0), abs=2e-3)  # unwrapped
        for message in listener.trajectories:
            check_trajectory_contract(message, ['arm_1', 'arm_2', 'arm_3', 'tool_rotation'])
        process.send_signal(stop_signal)
        code, stdout, stderr = stop_node(process, timeout=30)
    finally:
        listener.close()
        stop_node(process, timeout=30)  # on failure too: no node may outlive the test
    assert code == 0, stderr
    assert 'Traceback' not in stderr
    # a first start says what it does before it compiles, and how long it took
    assert stderr.count('loading the planning kernels') == 2, stderr
    assert stderr.count('planning kernels ready in') == 2, stderr
    for name in ('planner_node', 'simulator_node'):
        assert f'started {name}' in stdout and f'{name} exited with status 0' in stdout


def test_two_cells_in_namespaces_side_by_side_one_on_the_controller_topic():
    cells = [_bringup_cell('--namespace', '/cell1', '--trajectory-topic',
                           'joint_trajectory_controller/joint_trajectory'),
             _bringup_cell('--namespace', '/cell2')]
    listener = Listener('/cell1/joint_trajectory_controller/joint_trajectory')
    try:
        listener.wait_for_planners(states='/cell1/joint_states')
        listener.wait_for_planners(0, states='/cell2/joint_states')
        out = _call_when_up('--namespace', '/cell1', '--goal', *GOALS[0][:3], '--goal',
                            *GOALS[1][:3])
        assert out.returncode == 0, out.stdout + out.stderr
        data = json.loads(out.stdout)
        assert [m['status'] for m in data['moves']] == ['executed', 'executed']
        out = _call_when_up('--namespace', '/cell2', '--goal', *GOALS[2][:3])
        assert out.returncode == 0 and json.loads(out.stdout)['status'] == 'executed'
        # cell1's two moves ran back to back: the simulator reports once per trajectory it
        # executed to its end (one holding both, or the first too if it ended before the
        # second arrived); each move's outcome was the planner's, above
        assert spin_until(listener.node, lambda: len(listener.moves('/cell1/simulator_node'))
                          >= 1 and len(listener.moves('/cell2/simulator_node')) >= 1, 30.0)
        assert len(listener.moves('/cell1/simulator_node')) in (1, 2)
        assert len(listener.moves('/cell2/simulator_node')) == 1
        assert len(listener.trajectories) == 2  # cell1's plans on the controller's topic
        assert all(len(p.effort) == 0 for t in listener.trajectories for p in t.points)
        # Issue 24: every report is named after its node, and its hardware_id carries the
        # cell, so that a monitor tells the two cells apart.
        for cell in ('/cell1', '/cell2'):
            assert {f'{cell}/planner_node: {kind}' for kind in (
                'status', 'plan_pick_place', 'execution')} | {
                f'{cell}/simulator_node: {kind}' for kind in ('status', 'simulation')} <= \
                listener.names(), listener.statuses
        for name, hardware_id in listener.statuses:
            sender = name.rpartition(': ')[0]
            assert sender.split('/')[1] in ('cell1', 'cell2'), name
            assert hardware_id.rpartition('/')[0] == sender.rpartition('/')[0], (
                name, hardware_id)
            assert hardware_id.rpartition('/')[2] in ('delta_default', 'recorder'), hardware_id
    finally:
        listener.close()
        results = [stop_node(cell, timeout=30) for cell in cells]
    assert [code for code, _, _ in results] == [0, 0], [out + err for _, out, err in results]


def test_call_without_a_service_times_out_with_status_3():
    out = _cli('call', '--start', '0', '0', '-0.8', '--goal', '0.3', '0', '-0.8', '--timeout',
               '1')
    assert out.returncode == 3
    assert 'timeout' in out.stdout


def test_call_refuses_bad_arguments_with_status_2():
    out = _cli('call', '--start', '0', '0', '--goal', '0.3', '0', '-0.8')
    assert out.returncode == 2 and 'start size' in out.stderr
    out = _cli('call', '--start', '0', '0', '-0.8', '--goal', '0.3', '0', '-0.8', '--timeout',
               '-1')
    assert out.returncode == 2 and 'timeout' in out.stderr


def test_bringup_stops_every_child_at_once_and_escalates_as_launch_does(monkeypatch):
    # ros2 launch signals every node at once and escalates by itself; bring-up does the
    # same: SIGINT to all, SIGTERM to what is left after STOP_TIMEOUT, then SIGKILL.
    from bspline_pnp.ros import bringup
    monkeypatch.setattr(bringup, 'STOP_TIMEOUT', 0.05)
    events = []

    class Child:
        def __init__(self, name, stops_on):
            self.name, self.stops_on, self.code = name, stops_on, None

        def send_signal(self, signum):
            events.append((self.name, signum))
            if signum == self.stops_on:
                self.code = -signum if signum == signal.SIGKILL else 0

        def poll(self):
            return self.code

        def wait(self):
            return self.code

    children = [(bringup.RECORDER, Child(bringup.RECORDER, signal.SIGINT)),
                ('planner_node', Child('planner_node', signal.SIGINT)),
                ('simulator_node', Child('simulator_node', signal.SIGKILL))]
    lines = []
    assert bringup._stop(children, lines.append) == 1  # a child needed SIGKILL
    assert events[:3] == [(name, signal.SIGINT) for name, _ in children]
    assert events[3:] == [('simulator_node', signal.SIGTERM), ('simulator_node', signal.SIGKILL)]
    assert any('simulator_node did not stop' in line for line in lines)
