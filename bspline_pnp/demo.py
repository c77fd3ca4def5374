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

"""The end-to-end demo of ``make demo``: the planner node, two requests, a summary table.

Starts the planner node (default Delta) as a process, calls /plan_pick_place for the
paper's EAC and for a move between different pick and place heights with a tool turn,
receives the JointTrajectory of each as a drive bridge would, prints a table and stops
the node. Exit status 1 if anything failed.
"""

from __future__ import annotations

import subprocess
import sys
import time

from bspline_pnp.client import PlanClient, pose_message
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

MOVES = (('EAC (b = 0.7 m, h = 0.025 m)', (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)),
         ('different heights, tool turn', (-0.3, -0.1, -0.85, 0.0), (0.25, 0.15, -0.78, 0.5)))


def main() -> int:
    """Run the demo; return the exit status."""
    node_process = subprocess.Popen([sys.executable, '-m', 'bspline_pnp.planner_node'])
    print(f'demo: started planner_node (pid {node_process.pid})', flush=True)
    rclpy.init()
    client = PlanClient()
    received = []
    client.node.create_subscription(JointTrajectory, 'joint_trajectory', received.append,
                                    QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    rows, status = [], 0
    try:
        for label, start, goal in MOVES:
            print(f'demo: requesting {label} ...', flush=True)
            before = len(received)
            result = client.call(pose_message(start), pose_message(goal), timeout=30.0)
            client.spin_until(lambda: len(received) > before, time.monotonic() + 2.0)
            points = len(received[-1].points) if len(received) > before else 0
            rows.append((label, result, points))
            if result['status'] != 'planned' or points == 0:
                status = 1
    finally:
        client.destroy()
        rclpy.try_shutdown()
        node_process.send_signal(2)
        node_process.wait(timeout=20)
    print()
    print(f'{"move":>30} {"T [s]":>7} {"binding limit":>14} {"lambda":>7} {"k1":>6} {"k2":>6} '
          f'{"a_peak":>7} {"j_peak":>8} {"tau_max":>7} {"points":>6} {"plan [ms]":>9}')
    for label, result, points in rows:
        if result['status'] != 'planned':
            print(f'{label:>30}  {result["status"]}: {result.get("reason", "")}')
            continue
        torque = max(v for k, v in result.items() if k.startswith('peak_torque.'))
        print(f'{label:>30} {result["T"]:7.4f} {result["binding_limit"]:>14} '
              f'{result["lambda"]:7.3g} {result["k1"]:6.3f} {result["k2"]:6.3f} '
              f'{result["peak_acceleration"]:7.1f} {result["peak_jerk"]:8.0f} {torque:7.1f} '
              f'{points:6d} {result["plan_time"] * 1e3:9.2f}')
    print('\na_peak [m/s^2], j_peak [m/s^3]: Cartesian peaks; tau_max [N m]: largest joint '
          'torque; points: JointTrajectory points received by the drive-bridge subscriber')
    return status


if __name__ == '__main__':
    sys.exit(main())
