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

"""Benchmark: /plan_pick_place round trip against the floor of rclpy and DDS, in one run.

Starts the planner node (default Delta, EAC at 1 kHz) and a std_srvs/Trigger server as
processes, then times, from one client that spins ``spin_once`` until the future is done:
the GetPlan round trip of the EAC, the Trigger round trip (the floor), each request sent
to an idle node (30 ms apart, as requests come at a cell's cycle rate), and in this process
the plan itself (``pick_place.plan_request``) and its message conversion (the serialized
trajectory and path the node publishes, the response's Path as the node fills it). Prints
the round trip against the floor and the conversion time against their targets. Run it in
a private network namespace (``make bench`` does). Prints; asserts nothing.
"""

import statistics
import subprocess
import sys
import time

from bspline_pnp.ros import conversions
from bspline_pnp.ros.client import pose_message
from bspline_pnp.ros.pick_place import plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
from nav_msgs.srv import GetPlan
import rclpy
from std_srvs.srv import Trigger

REPEATS = 300
#: Issue 25's targets: round trip p50 at most twice the Trigger floor's, the message
#: conversion of the EAC (trajectory, dense path, response) at most 0.2 ms.
FLOOR_RATIO_TARGET = 2.0
CONVERSION_TARGET = 0.2e-3
#: Pause before each request [s], so that requests meet an idle node.
GAP = 0.03
START, GOAL = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)
TRIGGER_SERVER = """
import rclpy
from std_srvs.srv import Trigger
rclpy.init()
node = rclpy.create_node('trigger_server')
node.create_service(Trigger, 'trigger', lambda request, response: response)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def _round_trip(node, client, request):
    # The node is idle when a request arrives, as at a cell's cycle rate: let it finish
    # publishing the previous plan first (the gap is not timed).
    rclpy.spin_once(node, timeout_sec=GAP)
    began = time.perf_counter()
    future = client.call_async(request)
    while not future.done():
        rclpy.spin_once(node, timeout_sec=0.01)
    return time.perf_counter() - began, future.result()


def _stats(times):
    times = sorted(times)
    return statistics.median(times), times[int(0.99 * (len(times) - 1))]


def main():
    """Run the benchmark and print the table."""
    settings = build_settings(load_values(), 'bench')
    start, goal = PoseRequest('', START, (0, 0, 0, 1)), PoseRequest('', GOAL, (0, 0, 0, 1))
    outcome = plan_request(settings, start, goal)
    children = [subprocess.Popen([sys.executable, '-m', 'bspline_pnp.ros.planner_node']),
                subprocess.Popen([sys.executable, '-c', TRIGGER_SERVER])]
    rclpy.init()
    node = rclpy.create_node('bench_service_client')
    times = {'service': [], 'floor': [], 'plan': [], 'messages': []}
    try:
        plan_client = node.create_client(GetPlan, 'plan_pick_place')
        trigger_client = node.create_client(Trigger, 'trigger')
        assert plan_client.wait_for_service(timeout_sec=30) and \
            trigger_client.wait_for_service(timeout_sec=30)
        request = GetPlan.Request(start=pose_message(START), goal=pose_message(GOAL))
        assert len(_round_trip(node, plan_client, request)[1].plan.poses) == 5
        via = None  # the node fills one response Path again for each answer
        for _ in range(REPEATS):  # interleaved, so that all four see the same machine
            times['service'].append(_round_trip(node, plan_client, request)[0])
            times['floor'].append(_round_trip(node, trigger_client, Trigger.Request())[0])
            began = time.perf_counter()
            plan_request(settings, start, goal)
            times['plan'].append(time.perf_counter() - began)
            began = time.perf_counter()
            conversions.joint_trajectory(outcome, 'base_link', 0)
            conversions.dense_path(outcome, 'base_link', 0)
            via = conversions.via_path(outcome, 'base_link', 0, via)
            times['messages'].append(time.perf_counter() - began)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for child in children:
            child.send_signal(2)
            child.wait(timeout=10)
    service, floor, in_process, messages = (_stats(times[k]) for k in (
        'service', 'floor', 'plan', 'messages'))
    samples = len(outcome.result.joints.t)
    print(f'EAC on {settings.robot.name}, {samples} samples at 1 kHz, {REPEATS} runs each')
    print(f'{"":>44} {"p50 [ms]":>9} {"p99 [ms]":>9}')
    for name, (p50, p99) in (('GetPlan round trip /plan_pick_place', service),
                             ('std_srvs/Trigger round trip (floor)', floor),
                             ('in-process plan (plan_request)', in_process),
                             ('in-process message conversion', messages)):
        print(f'{name:>44} {p50 * 1e3:9.3f} {p99 * 1e3:9.3f}')
    budget = floor[0] + 2.0 * in_process[0]
    print(f'round trip p50 against floor + 2 x plan = {budget * 1e3:.3f} ms: '
          f'{service[0] / budget:.2f} of it')
    ratio = service[0] / floor[0]
    print(f'targets: round trip / Trigger floor {ratio:.2f}x (at most {FLOOR_RATIO_TARGET:g}x: '
          f'{"met" if ratio <= FLOOR_RATIO_TARGET else "NOT met"}); message conversion '
          f'{messages[0] * 1e3:.3f} ms (at most {CONVERSION_TARGET * 1e3:g} ms: '
          f'{"met" if messages[0] <= CONVERSION_TARGET else "NOT met"})')


if __name__ == '__main__':
    main()
