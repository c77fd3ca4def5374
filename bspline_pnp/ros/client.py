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
state; with several goals each is planned from where the last one ends, after the robot
has executed it (the client watches ``joint_states``). ``--namespace`` addresses the
nodes of one cell. Exit status: 0 planned, 1 planning failed, 3 timed out.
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
#: How long to wait for the planner's report after the response [s].
REPORT_WAIT = 0.5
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
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_report,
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

    def wait_for_outcome(self, plan_id: int, deadline: float):
        """Wait for the execution report of plan ``plan_id`` (None if none came in time)."""
        def match():
            for status in self._reports:
                if status.name != conversions.EXECUTION_NAME:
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
        deadline = time.monotonic() + timeout
        if not self.client.wait_for_service(timeout_sec=timeout):
            return {'status': 'timeout', 'reason': 'the service is not available'}
        began = time.perf_counter()
        future = self.client.call_async(GetPlan.Request(start=start, goal=goal))
        if not self.spin_until(future.done, deadline):
            self.client.remove_pending_request(future)
            return {'status': 'timeout', 'reason': f'no answer within {timeout:g} s'}
        round_trip = time.perf_counter() - began
        keys = (conversions.pose_text(start), conversions.pose_text(goal),
                self.node.get_namespace())
        report = self._wait_report(keys, min(deadline, time.monotonic() + REPORT_WAIT))
        plan = future.result().plan
        out = {'status': 'planned' if plan.poses else 'failed', 'round_trip': round_trip,
               'via_points': len(plan.poses)}
        if plan.poses:
            stamps = [p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in plan.poses]
            out['via_times'] = [(s - stamps[0]) * 1e-9 for s in stamps]  # exact to 1 ns
            out['T'] = out['via_times'][-1]
            out['via_points_xyz'] = [[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                     for p in plan.poses]
        if report is not None:
            out['report'] = report.message
            for kv in report.values:
                if kv.key not in out and kv.key not in ('start', 'goal'):
                    out[kv.key] = _number(kv.value)
        return out

    def _wait_report(self, keys, deadline: float):
        def match():
            for status in self._reports:
                values = {kv.key: kv.value for kv in status.values}
                node = values.get('node', '')
                if ((values.get('start'), values.get('goal')) == keys[:2]
                        and node.rsplit('/', 1)[0] in (keys[2].rstrip('/'), '')):
                    return status
            return None
        self.spin_until(lambda: match() is not None, deadline)
        return match()

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def call(start: Optional[Sequence[float]], goals: Sequence[Sequence[float]],
         timeout: float = 5.0, frame: str = '', namespace: str = '',
         args: Optional[list] = None) -> dict:
    """Call the running planner for each goal in turn (initializes and shuts down rclpy).

    The first goal is planned from ``start`` (None: from the robot's state); each later one
    from the robot's state after the previous move has been executed. After each plan the
    client waits for the planner's report of how the move ended (``execution``: executed,
    aborted, not started or superseded; ``status`` becomes that outcome), up to T +
    ``timeout``; where no joint_states arrive (no robot) the plan is not followed and the
    status stays ``planned``. Stops at the first goal that is not executed.

    Returns:
        The summary of the last request, with ``moves``: the summaries of all of them.
    """
    if not (math.isfinite(timeout) and timeout > 0.0):
        raise ValueError(f'timeout = {timeout!r} is outside the allowed range (0, inf)')
    rclpy.init(args=args)
    try:
        client = PlanClient(namespace=namespace)
        try:
            moves = []
            for k, goal in enumerate(goals):
                first = start if k == 0 else None
                result = client.call(pose_message(first, frame), pose_message(goal, frame),
                                     timeout)
                moves.append(result)
                if result['status'] != 'planned':
                    break
                # Where a robot (or the simulator) publishes joint_states, return only when
                # it is at rest again, so that the next request plans from the end. A plan
                # from the robot's state (or checked against it) shows that the planner
                # receives joint_states: then wait for them however long discovery takes.
                source = result.get('start_source')
                known = first is None or source in (START_FROM_STATE, START_CHECKED)
                if not client.robot_publishes_state(timeout, known):
                    continue  # no robot: nobody follows the move
                found = client.wait_for_outcome(int(result.get('plan_id', 0)),
                                                time.monotonic() + result['T'] + timeout)
                if found is None:
                    result['status'] = 'timeout'
                    result['reason'] = (f'no execution report within T + {timeout:g} s')
                    break
                result['status'], result['execution'] = found[0], found[1]
                if found[0] != 'executed':
                    break
            return dict(moves[-1], moves=moves) if len(goals) > 1 else moves[-1]
        finally:
            client.destroy()
    finally:
        rclpy.try_shutdown()
