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

"""A client of /plan_pick_place for machines without the ``ros2`` command.

``bspline-pnp call [--start X Y Z [YAW]] --goal X Y Z [YAW] [--goal ...]`` sends GetPlan
requests, waits for each answer and for the planner's report on ``/diagnostics`` about
it, and prints a compact summary. Without ``--start`` the planner plans from the robot's
state; several goals are sent at once, and the planner runs them back to back, each from
the goal before it. The client then waits for each move's outcome. ``--namespace``
addresses the nodes of one cell. Exit status: 0 executed (or planned, with no robot to
follow), 1 planning failed, 3 timed out, 4 aborted, not started or superseded.
"""

from __future__ import annotations

import math
import time
from typing import Optional, Sequence

from bspline_pnp.ros import conversions
from bspline_pnp.ros.pick_place import START_CHECKED, START_FROM_STATE, yaw_quaternion
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.srv import GetPlan
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

EXIT_FAILED = 1
EXIT_TIMEOUT = 3
#: How long to wait for a first JointState before taking it that no robot publishes one [s].
STATE_WAIT = 1.0


def pose_message(values: Optional[Sequence[float]], frame: str = '') -> PoseStamped:
    """Build a PoseStamped from x y z [yaw] [m, rad]; None: "from the current state".

    The current state is asked for with a quaternion of all zeros (see
    ``pick_place.from_current_state``).
    """
    pose = PoseStamped()
    if values is None:
        pose.header.frame_id = frame
        pose.pose.orientation.w = 0.0
        return pose
    pose.header.frame_id = frame
    position, orientation = pose.pose.position, pose.pose.orientation
    position.x, position.y, position.z = (float(v) for v in values[:3])
    yaw = float(values[3]) if len(values) > 3 else 0.0
    orientation.x, orientation.y, orientation.z, orientation.w = yaw_quaternion(yaw)
    return pose


def _number(text: str):
    """Return the report value as a float where it is a number, else the text."""
    try:
        return float(text)
    except ValueError:
        return text


class PlanClient:
    """A small node that calls /plan_pick_place and collects the matching report."""

    def __init__(self, service: str = 'plan_pick_place', namespace: str = ''):
        """Create the node (in ``namespace``), the service client and the subscriptions.

        A relative ``service`` name resolves in the namespace (``/cell1/plan_pick_place``).
        """
        self.node = Node(f'bspline_pnp_client_{id(self):x}', namespace=namespace or '/')
        self.client = self.node.create_client(GetPlan, service)
        self._reports: list = []
        self.state = None  # the last JointState of the robot
        self._diagnostics = self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_report,
            QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        self.node.create_subscription(JointState, 'joint_states', self._on_state, QoSProfile(
            depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def _on_report(self, message: DiagnosticArray) -> None:
        self._reports.extend(message.status)

    def _on_state(self, message: JointState) -> None:
        self.state = message

    def robot_publishes_state(self, timeout: float, known: bool = False) -> bool:
        """Return whether a JointState of the robot arrives.

        Waits up to ``timeout`` [s]. Unless the robot is ``known`` to publish (the planner
        planned from its state), it gives up after ``STATE_WAIT`` if the graph shows no
        publisher of joint_states.
        """
        began = time.monotonic()
        topic = self.node.resolve_topic_name('joint_states')

        def decided():
            return self.state is not None or (not known
                                              and time.monotonic() - began > STATE_WAIT
                                              and self.node.count_publishers(topic) == 0)
        self.spin_until(decided, began + timeout)
        return self.state is not None

    def wait_for_outcome(self, plan_id: int, deadline: float, node: str = ''):
        """Wait for the execution report of plan ``plan_id`` (None if none came in time).

        ``node``: the planner that made the plan (its plan ids are its own), if known.
        """
        def match():
            for status in self._reports:
                if not conversions.is_report(status, conversions.EXECUTION_NAME, node):
                    continue
                values = {kv.key: kv.value for kv in status.values}
                if values.get('plan_id') == str(plan_id):
                    return values['outcome'], status.message
            return None
        self.spin_until(lambda: match() is not None, deadline)
        return match()

    def spin_until(self, done, deadline: float) -> bool:
        """Spin until done() or the monotonic deadline [s]; return done()."""
        while not done():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            rclpy.spin_once(self.node, timeout_sec=min(remaining, 0.05))
        return True

    def call(self, start: PoseStamped, goal: PoseStamped, timeout: float) -> dict:
        """Send one request; return a summary dict with 'status' planned/failed/timeout."""
        return self.call_all([(start, goal)], timeout)[0]

    def call_all(self, requests: Sequence[tuple], timeout: float) -> list:
        """Send every (start, goal) request at once; return a summary dict for each.

        The planner serves them in order: each one that arrives while a move of ours
        executes is planned from the goal of the one before it (moves back to back).
        """
        deadline = time.monotonic() + timeout
        if not self.client.wait_for_service(timeout_sec=timeout):
            return [{'status': 'timeout', 'reason': 'the service is not available'}
                    for _ in requests]
        # Each answer's report comes on /diagnostics, which is volatile: one published before
        # our reader is matched with the planner's writer is lost, and so is the plan id that
        # follows the move. The writer was announced before the service it answers on, so
        # once the service is there it is known: wait until every known writer is matched.
        self.spin_until(lambda: self._diagnostics.get_publisher_count() >= max(
            1, self.node.count_publishers('/diagnostics')), deadline)
        began = time.perf_counter()
        # the reports of these requests come after those heard so far
        taken = set(range(len(self._reports)))
        futures = [self.client.call_async(GetPlan.Request(start=start, goal=goal))
                   for start, goal in requests]
        out = []
        for (start, goal), future in zip(requests, futures):
            if not self.spin_until(future.done, deadline):
                self.client.remove_pending_request(future)
                out.append({'status': 'timeout', 'reason': f'no answer within {timeout:g} s'})
                continue
            keys = (conversions.pose_text(start), conversions.pose_text(goal),
                    self.node.get_namespace())
            # Up to the deadline: the planner publishes one report per answer, but under load
            # a reliable sample can take the middleware a second or more (measured: 0.8 s
            # for the report, 2.7 s for an answer on a starved 2-core machine).
            report = self._wait_report(keys, deadline, taken)
            out.append(self._summary(future.result().plan, report,
                                     time.perf_counter() - began, timeout))
        return out

    @staticmethod
    def _summary(plan, report, round_trip: float, timeout: float) -> dict:
        out = {'status': 'planned' if plan.poses else 'failed', 'round_trip': round_trip,
               'via_points': len(plan.poses)}
        if plan.poses:
            stamps = [p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in plan.poses]
            out['via_times'] = [(s - stamps[0]) * 1e-9 for s in stamps]  # exact to 1 ns
            out['T'] = out['via_times'][-1]
            out['via_points_xyz'] = [[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                     for p in plan.poses]
        if report is None:
            out['reason'] = f'no report of this plan on /diagnostics within {timeout:g} s'
        else:
            out['report'] = report.message
            for kv in report.values:
                if kv.key not in out and kv.key not in ('start', 'goal'):
                    out[kv.key] = _number(kv.value)
        return out

    def _wait_report(self, keys, deadline: float, taken: set):
        """Return the first report of a request (start and goal texts) not ``taken`` yet."""
        def match():
            for k, status in enumerate(self._reports):
                if k in taken or not conversions.is_report(status, conversions.DIAGNOSTIC_NAME):
                    continue
                values = {kv.key: kv.value for kv in status.values}
                node = values.get('node', '')
                if ((values.get('start'), values.get('goal')) == keys[:2]
                        and node.rsplit('/', 1)[0] in (keys[2].rstrip('/'), '')):
                    return k
            return None
        self.spin_until(lambda: match() is not None, deadline)
        found = match()
        if found is None:
            return None
        taken.add(found)
        return self._reports[found]

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def call(start: Optional[Sequence[float]], goals: Sequence[Sequence[float]],
         timeout: float = 5.0, frame: str = '', namespace: str = '',
         args: Optional[list] = None) -> dict:
    """Call the running planner with every goal at once (initializes and shuts down rclpy).

    The first goal is planned from ``start`` (None: from the robot's state), each later one
    from the goal before it: the planner queues them back to back (``dwell`` apart). Then
    the client waits for the planner's report of how each move ended (``execution``:
    executed, aborted, not started or superseded; ``status`` becomes that outcome), up to
    the moves' T + ``timeout``; where no joint_states arrive (no robot) the plans are not
    followed and the status stays ``planned``.

    Returns:
        The summary of the first request that was not executed (else of the last), with
        ``moves``: the summaries of all of them, when there are several.
    """
    if not (math.isfinite(timeout) and timeout > 0.0):
        raise ValueError(f'timeout = {timeout!r} is outside the allowed range (0, inf)')
    rclpy.init(args=args)
    try:
        client = PlanClient(namespace=namespace)
        try:
            requests = [(pose_message(start if k == 0 else None, frame),
                         pose_message(goal, frame)) for k, goal in enumerate(goals)]
            moves = client.call_all(requests, timeout)
            planned = [m for m in moves if m['status'] == 'planned']
            # A plan from the robot's state (or checked against it) shows that the planner
            # receives joint_states: then wait for them however long discovery takes.
            known = start is None or any(m.get('start_source') in (
                START_FROM_STATE, START_CHECKED) for m in planned)
            if planned and client.robot_publishes_state(timeout, known):
                deadline = time.monotonic() + sum(m['T'] for m in planned) + timeout
                for move in planned:
                    if 'plan_id' not in move:  # no report: nothing names its outcome
                        move['status'] = 'timeout'
                        continue
                    found = client.wait_for_outcome(int(move['plan_id']), deadline,
                                                    str(move.get('node', '')))
                    if found is None:
                        move['status'] = 'timeout'
                        move['reason'] = ("no execution report within the moves' T + "
                                          f'{timeout:g} s')
                    else:
                        move['status'], move['execution'] = found
            worst = next((m for m in moves if m['status'] not in ('planned', 'executed')),
                         moves[-1])
            return dict(worst, moves=moves) if len(goals) > 1 else worst
        finally:
            client.destroy()
    finally:
        rclpy.try_shutdown()
