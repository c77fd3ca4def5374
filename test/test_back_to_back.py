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

"""Moves back to back in simulation: queued on the goal of the move under way, no idle gap.

One bring-up (planner with ``dwell`` 0.1 s, the simulator publishing joint_states at 100 Hz)
serves both tests. The gaps between moves are measured from the joint states the robot
published: how much later than planned each move left its start and reached its goal,
fitted between the samples on the tool's distance from them over the way out and in.
Marked ``realtime``: ``make test`` runs these alone, since the simulator must keep to the
wall clock (a parallel worker on a 2-core machine starved it: a trajectory taken in
200 ms late, and the cycle, rightly, reported aborted).
"""

import sys
import threading
import time

from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros.client import PlanClient, pose_message
from bspline_pnp.ros.pick_place import START_QUEUED
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import planner_has_state, spin_until, start_process, stop_node
from scipy.optimize import minimize_scalar
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

pytestmark = [pytest.mark.ros, pytest.mark.realtime]
DWELL = 0.1
#: Distance of the tool from a move's start or goal that marks its departure or arrival,
#: and one that it reaches only on its way [m].
EPSILON = 2e-3
FAR = 2e-2
#: The gaps are fitted on the tool's way within this of each move's start and goal [m].
NEAR = 0.1
ROBOT = load_robot('delta')
PICK, PLACE, OTHER = (-0.3, 0.0, -0.8), (0.3, 0.1, -0.8), (0.0, -0.25, -0.85)
CYCLE = [PICK, PLACE, PICK, OTHER, PICK, PLACE, PICK, OTHER, PICK, PLACE]  # from PLACE
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)


def _stamp(message) -> float:
    return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9


class Cell:
    """The bring-up, and a client that records joint states, trajectories and paths."""

    def __init__(self, folder):
        planner = folder / 'planner.yaml'
        planner.write_text(f'planner_node:\n  ros__parameters:\n    dwell: {DWELL}\n')
        simulator = folder / 'simulator.yaml'
        simulator.write_text('simulator_node:\n  ros__parameters:\n'
                             '    joint_state_rate: 100.0\n')
        self.process = start_process([sys.executable, '-m', 'bspline_pnp.tools.cli', 'bringup',
                                      '--planner-config', str(planner),
                                      '--simulator-config', str(simulator)])
        rclpy.init()
        self.client = PlanClient()
        # What the cell publishes, taken by a node of its own on a thread of its own: a
        # reliable reader that keeps up, so that it never holds the simulator up.
        self.node = rclpy.create_node('back_to_back_recorder')
        self.states, self.trajectories, self.paths, self.reports = [], [], [], []
        self.node.create_subscription(JointState, 'joint_states', self.states.append, RELIABLE)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.reports.extend(m.status), RELIABLE)
        self.node.create_subscription(JointTrajectory, 'joint_trajectory',
                                      self.trajectories.append, RELIABLE)
        self.node.create_subscription(Path, 'planned_path', self.paths.append, RELIABLE)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def run(self, goals, timeout=20.0):
        """Send every goal at once; wait for each outcome; return the summaries."""
        requests = [(pose_message(None), pose_message(goal)) for goal in goals]
        moves = self.client.call_all(requests, timeout)
        assert all(m['status'] == 'planned' and 'plan_id' in m for m in moves), moves
        for move in moves:
            found = self.client.wait_for_outcome(int(move['plan_id']), time.monotonic()
                                                 + timeout)
            assert found is not None, move
            move['status'], move['execution'] = found
        return moves

    def close(self):
        self.executor.shutdown()
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        self.client.destroy()
        rclpy.try_shutdown()
        return stop_node(self.process, timeout=30)


@pytest.fixture(scope='module')
def cell(tmp_path_factory):
    made = Cell(tmp_path_factory.mktemp('back_to_back'))
    try:
        assert spin_until(made.client.node, lambda: len(made.states) > 10, 120.0)
        assert made.client.client.wait_for_service(timeout_sec=60.0)
        # the moves are planned from the robot's state: the planner must have it too
        assert spin_until(made.client.node, lambda: planner_has_state(made.reports), 60.0)
        yield made
    finally:
        code, _, err = made.close()
        assert code == 0, err


def test_a_request_mid_move_is_planned_from_the_queued_goal(cell):
    client = cell.client
    before = len(cell.trajectories)
    [first] = client.call_all([(pose_message(None), pose_message(PICK))], 10.0)
    assert first['status'] == 'planned' and first['start_source'] == 'robot state', first
    assert spin_until(client.node, lambda: len(cell.trajectories) > before, 10.0)
    sent = len(cell.trajectories)
    spin_until(client.node, lambda: False, 0.08)  # 80 ms into the move
    [second] = client.call_all([(pose_message(None), pose_message(PLACE))], 10.0)
    assert second['start_source'] == f'{START_QUEUED} {int(first["plan_id"])}', second
    assert spin_until(client.node, lambda: len(cell.trajectories) > sent
                      and len(cell.paths) >= 2, 10.0)
    # One trajectory: the rest of the first move from where it is, then the second. It
    # starts on the path under way, neither at the first move's start nor at its goal.
    alone, trajectory = cell.trajectories[sent - 1], cell.trajectories[-1]
    start = np.array(trajectory.points[0].positions)
    for end in (alone.points[0], alone.points[-1]):
        assert np.max(np.abs(start - np.array(end.positions))) > 0.01
    # stamped with the instant its first point is the move under way's
    assert trajectory.points[0].time_from_start.nanosec == 0 and trajectory.header.stamp.sec
    # Planned from the first one's goal, dwell after its end (the planned paths' stamps).
    paths = cell.paths[-2:]
    gap = _stamp(paths[1].poses[0]) - _stamp(paths[0].poses[-1])
    assert gap == pytest.approx(DWELL, abs=1e-6)
    p = paths[1].poses[0].pose.position
    assert np.allclose([p.x, p.y, p.z], PICK, atol=1e-9)
    for plan_id in (int(first['plan_id']), int(second['plan_id'])):
        outcome = client.wait_for_outcome(plan_id, time.monotonic() + 10.0)
        assert outcome[0] == 'executed', outcome


def _crossings(times, positions, start, goal, since=0):
    """Return (departure from start, arrival at goal) of a tool path, to within EPSILON.

    The departure is the last exit from the start's EPSILON ball before the tool is
    FAR from it (a wobble at rest is no departure), the arrival the first entry into the
    goal's after that. Searched from sample ``since`` on; also returns the arrival sample.
    """
    from_start = np.linalg.norm(positions - start, axis=1)
    gone = int(np.argmax((from_start > FAR) & (np.arange(len(times)) >= since)))
    assert from_start[gone] > FAR
    inside = np.nonzero(from_start[:gone] <= EPSILON)[0]
    assert inside.size and inside[-1] >= since
    leaves = int(inside[-1]) + 1
    to_goal = np.linalg.norm(positions - goal, axis=1)
    near = to_goal < EPSILON
    near[:gone] = False
    arrives = int(np.argmax(near))
    assert near[arrives]
    return _crossing(times, from_start, leaves), _crossing(times, to_goal, arrives), arrives


def _crossing(times, distance, k):
    """Return when distance crossed EPSILON between samples k - 1 and k (linearly)."""
    share = (EPSILON - distance[k - 1]) / (distance[k] - distance[k - 1])
    return times[k - 1] + share * (times[k] - times[k - 1])


def test_a_ten_move_cycle_runs_back_to_back_with_the_dwell_between_moves(cell):
    # The joint states heard are this machine's latest, and the robot is at rest.
    assert spin_until(cell.client.node, lambda: len(cell.states) > 10
                      and _stamp(cell.states[-1]) > time.time() - 0.05
                      and np.max(np.abs(np.array(cell.states[-1].position)
                                        - cell.states[-10].position)) < 1e-6, 10.0)
    before_paths = len(cell.paths)
    moves = cell.run(CYCLE)
    assert [m['status'] for m in moves] == ['executed'] * len(CYCLE), [
        m.get('execution') for m in moves]
    assert all(m['start_source'].startswith(START_QUEUED) for m in moves[1:]), moves
    assert spin_until(cell.client.node, lambda: len(cell.paths) >= before_paths + len(CYCLE),
                      10.0)
    paths = cell.paths[before_paths:before_paths + len(CYCLE)]
    last = _stamp(paths[-1].poses[-1])
    assert spin_until(cell.client.node, lambda: _stamp(cell.states[-1]) > last + 0.2, 10.0)
    first = _stamp(paths[0].poses[0]) - DWELL / 2  # the robot's clock is this machine's
    states = [s for s in cell.states if first < _stamp(s) < last + 0.2]
    times = np.array([_stamp(s) for s in states])
    assert np.all(np.diff(times) > 0.0) and np.max(np.diff(times)) < 0.015  # 100 Hz, no hole
    tool = ROBOT.forward_kinematics(np.array([s.position for s in states]))[0]
    shifts, since = [], 0
    for path in paths:  # in order: the joint states are searched from the last arrival on
        planned_times = np.array([_stamp(p) for p in path.poses])
        xyz = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                        for p in path.poses])
        planned = _crossings(planned_times, xyz, xyz[0], xyz[-1])
        measured = _crossings(times, tool, xyz[0], xyz[-1], since)
        since = measured[2]
        # how much later than planned the robot left and arrived, fitted on the whole way
        # out of the start and into the goal (precise between the samples)
        shifts.append([_shift(times, tool, planned_times, xyz, end, rough)
                       for end, rough in ((xyz[0], measured[0] - planned[0]),
                                          (xyz[-1], measured[1] - planned[1]))])
    # Between a move's arrival and the next one's departure, as planned (dwell apart).
    gaps = [DWELL + shifts[k + 1][0] - shifts[k][1] for k in range(len(CYCLE) - 1)]
    # in full (pytest shortens a tuple's repr): the shifts say which move was off
    assert np.max(np.abs(np.array(gaps) - DWELL)) <= 0.002, (
        f'gaps [ms] {np.round(np.array(gaps) * 1e3, 2).tolist()}; departure and arrival '
        f'later than planned [ms] {np.round(np.array(shifts) * 1e3, 2).tolist()}; '
        f'executions {[m.get("execution") for m in moves]}')
    cycle = (_stamp(paths[-1].poses[-1]) + shifts[-1][1]
             - _stamp(paths[0].poses[0]) - shifts[0][0])
    print(f'{len(CYCLE)} moves back to back in {cycle:.4f} s: '
          f'{len(CYCLE) / 2 / cycle * 60:.1f} picks per minute; gaps {np.round(gaps, 4)}')


def _shift(times, tool, planned_times, xyz, end, rough):
    """Fit the delay of the measured distance from ``end`` to the planned one [s].

    Over the samples between EPSILON / 2 and NEAR from ``end`` within 0.15 s of the rough
    crossing estimate.
    """
    planned = np.linalg.norm(xyz - end, axis=1)
    measured = np.linalg.norm(tool - end, axis=1)
    near = planned_times[np.argmin(np.abs(planned - EPSILON))] + rough
    use = ((measured > EPSILON / 2) & (measured < NEAR) & (np.abs(times - near) < 0.15))
    assert np.count_nonzero(use) >= 4

    def misfit(shift):
        return float(np.sum((measured[use] - np.interp(times[use] - shift, planned_times,
                                                       planned)) ** 2))
    return minimize_scalar(misfit, bounds=(rough - 0.05, rough + 0.05),
                           method='bounded', options={'xatol': 1e-6}).x
