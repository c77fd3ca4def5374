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
the GetPlan round trip of the EAC and the Trigger round trip (the floor), each request sent
30 ms after the last answer (to an idle node, as requests come at a cell's cycle rate) and
then back to back (a caller that asks again as soon as it has the answer), and in this
process, between the back-to-back requests,
the plan itself (``pick_place.plan_request``) and its message conversion (the serialized
trajectory and path the node publishes, the response's Path as the node fills it). The
servers are started again for each of ROUNDS rounds. Prints the times of all rounds, the
round trip against the floor in each round and their median against the target, and the
conversion time against its target. Run it in a private network namespace (``make bench``
does). Prints; asserts nothing.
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

REPEATS = 200
#: Rounds, each with both servers started again: the ratio moves from one start to the
#: next on a small machine (where the processes and their threads run), more than
#: within one.
ROUNDS = 3
#: Issue 25's targets: round trip p50 at most twice the Trigger floor's, the message
#: conversion of the EAC (trajectory, dense path, response) at most 0.2 ms.
FLOOR_RATIO_TARGET = 2.0
CONVERSION_TARGET = 0.2e-3
#: Pauses before each request [s], not timed: requests at a cell's cycle rate meet a node
#: idle for 30 ms or more (asleep: on this project's VM a process woken from sleep runs
#: about twice as slowly for its first milliseconds); 0 is a caller that asks again as
#: soon as it has the answer and timed the in-process lines (about 0.6 ms: back to back).
GAPS = (0.03, 0.0)
START, GOAL = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)
TRIGGER_SERVER = """
import rclpy
from rclpy.executors import ExternalShutdownException
from std_srvs.srv import Trigger
rclpy.init()
node = rclpy.create_node('trigger_server')
node.create_service(Trigger, 'trigger', lambda request, response: response)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def _round_trip(node, client, request, gap):
    if gap > 0.0:
        time.sleep(gap)  # (spin_once would not wait: the client has always something ready)
    began = time.perf_counter()
    future = client.call_async(request)
    while not future.done():
        rclpy.spin_once(node, timeout_sec=0.01)
    return time.perf_counter() - began, future.result()


def _pause(gap: float) -> str:
    return f'{gap * 1e3:g} ms after the last' if gap > 0.0 else 'back to back'


def _stats(times):
    times = sorted(times)
    return statistics.median(times), times[int(0.99 * (len(times) - 1))]


def _round(node, settings, start, goal, outcome, times) -> dict:
    """Start both servers, time REPEATS interleaved requests per gap, stop them.

    Returns the (GetPlan, Trigger) round trip p50 of each gap.
    """
    children = [subprocess.Popen([sys.executable, '-m', 'bspline_pnp.ros.planner_node']),
                subprocess.Popen([sys.executable, '-c', TRIGGER_SERVER])]
    plan_client = node.create_client(GetPlan, 'plan_pick_place')
    trigger_client = node.create_client(Trigger, 'trigger')
    out = {}
    try:
        assert plan_client.wait_for_service(timeout_sec=30) and \
            trigger_client.wait_for_service(timeout_sec=30)
        request = GetPlan.Request(start=pose_message(START), goal=pose_message(GOAL))
        assert len(_round_trip(node, plan_client, request, GAPS[0])[1].plan.poses) == 5
        via = None  # the node fills one response Path again for each answer
        for gap in GAPS:
            service, floor = [], []
            for _ in range(REPEATS):  # interleaved, so that all four see the same machine
                service.append(_round_trip(node, plan_client, request, gap)[0])
                floor.append(_round_trip(node, trigger_client, Trigger.Request(), gap)[0])
                if gap > 0.0:
                    continue  # the in-process lines between back-to-back requests
                began = time.perf_counter()
                plan_request(settings, start, goal)
                times['plan'].append(time.perf_counter() - began)
                began = time.perf_counter()
                conversions.joint_trajectory(outcome, 'base_link', 0)
                conversions.dense_path(outcome, 'base_link', 0)
                via = conversions.via_path(outcome, 'base_link', 0, via)
                times['messages'].append(time.perf_counter() - began)
            times[gap, 'service'] += service
            times[gap, 'floor'] += floor
            out[gap] = statistics.median(service), statistics.median(floor)
    finally:
        node.destroy_client(plan_client)
        node.destroy_client(trigger_client)
        for child in children:
            child.send_signal(2)
            child.wait(timeout=10)
    return out


def main():
    """Run the benchmark and print the table."""
    settings = build_settings(load_values(), 'bench')
    start, goal = PoseRequest('', START, (0, 0, 0, 1)), PoseRequest('', GOAL, (0, 0, 0, 1))
    outcome = plan_request(settings, start, goal)
    rclpy.init()
    node = rclpy.create_node('bench_service_client')
    times = {'plan': [], 'messages': []}
    for gap in GAPS:
        times[gap, 'service'], times[gap, 'floor'] = [], []
    try:
        rounds = [_round(node, settings, start, goal, outcome, times) for _ in range(ROUNDS)]
    finally:
        node.destroy_node()
        rclpy.shutdown()
    samples = len(outcome.result.joints.t)
    print(f'EAC on {settings.robot.name}, {samples} samples at 1 kHz, {ROUNDS} rounds of '
          f'{REPEATS} requests per pause (both servers started again for each round)')
    print(f'{"":>50} {"p50 [ms]":>9} {"p99 [ms]":>9}')
    rows = []
    for gap in GAPS:
        rows += [(f'GetPlan round trip, {_pause(gap)}', times[gap, 'service']),
                 (f'Trigger round trip (floor), {_pause(gap)}', times[gap, 'floor'])]
    rows += [('in-process plan (plan_request), between them', times['plan']),
             ('in-process message conversion', times['messages'])]
    for name, values in rows:
        p50, p99 = _stats(values)
        print(f'{name:>50} {p50 * 1e3:9.3f} {p99 * 1e3:9.3f}')
    ratios = {gap: statistics.median(r[gap][0] / r[gap][1] for r in rounds) for gap in GAPS}
    for gap in GAPS:
        each = ', '.join(f'{r[gap][0] / r[gap][1]:.2f}x' for r in rounds)
        print(f'round trip / Trigger floor, {_pause(gap)}: {each} (the p50 of each round), '
              f'median {ratios[gap]:.2f}x')
    messages = _stats(times['messages'])[0]
    verdict = {True: 'met', False: 'NOT met'}
    print(f'targets: round trip / Trigger floor at most {FLOOR_RATIO_TARGET:g}x: '
          + '; '.join(f'{ratios[gap]:.2f}x {_pause(gap)} '
                      f'({verdict[ratios[gap] <= FLOOR_RATIO_TARGET]})' for gap in GAPS)
          + f'; message conversion {messages * 1e3:.3f} ms (at most '
          f'{CONVERSION_TARGET * 1e3:g} ms: {verdict[messages <= CONVERSION_TARGET]})')


if __name__ == '__main__':
    main()
