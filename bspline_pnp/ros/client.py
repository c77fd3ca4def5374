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

``bspline-pnp call --start X Y Z [YAW] --goal X Y Z [YAW]`` sends one GetPlan request,
waits for the answer and for the planner's report on ``/diagnostics`` about it, and
prints a compact summary. Exit status: 0 planned, 1 planning failed, 3 timed out.
"""

from __future__ import annotations

import math
import time
from typing import Optional, Sequence

from bspline_pnp.ros import conversions
from bspline_pnp.ros.pick_place import yaw_quaternion
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.srv import GetPlan
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

EXIT_FAILED = 1
EXIT_TIMEOUT = 3
#: How long to wait for the planner's report after the response [s].
REPORT_WAIT = 0.5


def pose_message(values: Sequence[float], frame: str = '') -> PoseStamped:
    """Build a PoseStamped from x y z [yaw] [m, rad]."""
    pose = PoseStamped()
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

    def __init__(self, service: str = '/plan_pick_place'):
        """Create the node, the service client and the diagnostics subscription."""
        self.node = Node(f'bspline_pnp_client_{id(self):x}')
        self.client = self.node.create_client(GetPlan, service)
        self._reports: list = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_report,
                                      QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))

    def _on_report(self, message: DiagnosticArray) -> None:
        self._reports.extend(message.status)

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
        keys = (conversions.pose_text(start), conversions.pose_text(goal))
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
                if (values.get('start'), values.get('goal')) == keys:
                    return status
            return None
        self.spin_until(lambda: match() is not None, deadline)
        return match()

    def destroy(self) -> None:
        """Destroy the node."""
        self.node.destroy_node()


def call(start: Sequence[float], goal: Sequence[float], timeout: float = 5.0,
         frame: str = '', args: Optional[list] = None) -> dict:
    """Call the running planner once (initializes and shuts down rclpy)."""
    if not (math.isfinite(timeout) and timeout > 0.0):
        raise ValueError(f'timeout = {timeout!r} is outside the allowed range (0, inf)')
    rclpy.init(args=args)
    try:
        client = PlanClient()
        try:
            return client.call(pose_message(start, frame), pose_message(goal, frame), timeout)
        finally:
            client.destroy()
    finally:
        rclpy.try_shutdown()
