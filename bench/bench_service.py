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
conversion time against its target. Then one more round with both servers stamping each
request (CLOCK_MONOTONIC, which the processes share) as rclpy's executor takes it, has it
deserialized, calls back and has sent the answer: where the round trip goes, phase by
phase against the Trigger's, and what the round trip would be with a callback that took no
time (rclpy's message conversion of GetPlan, on both ends, is the rest). Run it in a
private network namespace (``make bench`` does). Prints; asserts nothing.
"""

import json
import os
import statistics
import subprocess
import sys
import tempfile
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

#: Run before a server's own code in the phase round: rclpy's executor wrapped to stamp
#: each request it serves (written to the file $STAMPS as JSON when the process exits).
STAMPED = """
import atexit, json, os, sys, time
import rclpy.executors
clock = lambda: time.clock_gettime_ns(time.CLOCK_MONOTONIC)
stamps = []
take_service = rclpy.executors.Executor._take_service

def stamped_take(executor, service):
    taken = clock()
    call = take_service(executor, service)
    if call is None:
        return None
    stamp = {'taken': taken, 'deserialized': clock()}
    callback = service.callback

    def stamped_callback(request, response):
        stamp['callback'] = clock()
        try:
            return callback(request, response)
        finally:
            stamp['answered'] = clock()

    async def run():
        service.callback = stamped_callback
        try:
            await call()
        finally:
            service.callback = callback
        stamp['sent'] = clock()
        stamps.append(stamp)
    return run

rclpy.executors.Executor._take_service = stamped_take
atexit.register(lambda: json.dump(stamps, open(os.environ['STAMPS'], 'w')))
"""
PLANNER = 'from bspline_pnp.ros import planner_node\nsys.exit(planner_node.main())\n'
#: The phases of a round trip: (name, from, to) in the client's and the server's stamps.
PHASES = (('request to the node', 'asked', 'taken'),
          ('request deserialized', 'taken', 'deserialized'),
          ('executor to the callback', 'deserialized', 'callback'),
          ('callback', 'callback', 'answered'),
          ('response serialized and sent', 'answered', 'sent'),
          ('response to the client, deserialized', 'sent', 'received'))


def _round_trip(node, client, request, gap):
    if gap > 0.0:
        time.sleep(gap)  # (spin_once would not wait: the client has always something ready)
    asked = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
    future = client.call_async(request)
    while not future.done():
        rclpy.spin_once(node, timeout_sec=0.01)
    received = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
    return (received - asked) * 1e-9, future.result(), {'asked': asked, 'received': received}


def _pause(gap: float) -> str:
    return f'{gap * 1e3:g} ms after the last' if gap > 0.0 else 'back to back'


def _stats(times):
    times = sorted(times)
    return statistics.median(times), times[int(0.99 * (len(times) - 1))]


def _round(node, settings, start, goal, outcome, times, stamps=None) -> dict:
    """Start both servers, time REPEATS interleaved requests per gap, stop them.

    Returns the (GetPlan, Trigger) round trip p50 of each gap. With ``stamps`` (a folder),
    the servers stamp each request: returns the phases of each instead (``_phases``).
    """
    codes = [['-m', 'bspline_pnp.ros.planner_node'], ['-c', TRIGGER_SERVER]]
    envs = [None, None]
    if stamps is not None:
        codes = [['-c', STAMPED + PLANNER], ['-c', STAMPED + TRIGGER_SERVER]]
        envs = [dict(os.environ, STAMPS=os.path.join(stamps, name))
                for name in ('service', 'floor')]
    children = [subprocess.Popen([sys.executable, *code], env=env)
                for code, env in zip(codes, envs)]
    asked = {'service': [], 'floor': []}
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
                took, _, stamp = _round_trip(node, plan_client, request, gap)
                service.append(took)
                asked['service'].append(stamp)
                took, _, stamp = _round_trip(node, trigger_client, Trigger.Request(), gap)
                floor.append(took)
                asked['floor'].append(stamp)
                if stamps is not None or gap > 0.0:
                    continue  # the in-process lines between back-to-back requests
                began = time.perf_counter()
                plan_request(settings, start, goal)
                times['plan'].append(time.perf_counter() - began)
                began = time.perf_counter()
                conversions.joint_trajectory(outcome, 'base_link', 0)
                conversions.dense_path(outcome, 'base_link', 0)
                via = conversions.via_path(outcome, 'base_link', 0, via)
                times['messages'].append(time.perf_counter() - began)
            if stamps is None:
                times[gap, 'service'] += service
                times[gap, 'floor'] += floor
            out[gap] = statistics.median(service), statistics.median(floor)
    finally:
        node.destroy_client(plan_client)
        node.destroy_client(trigger_client)
        for child in children:
            child.send_signal(2)
            child.wait(timeout=10)
    return out if stamps is None else _phases(stamps, asked)


def _phases(folder, asked) -> dict:
    """Return {(gap, server): {phase: p50 [s]}} from the client's and the servers' stamps."""
    out = {}
    for server, ours in asked.items():
        with open(os.path.join(folder, server), encoding='utf-8') as stream:
            theirs = json.load(stream)[-len(ours):]  # the planner's first is the check
        assert len(theirs) == len(ours) == REPEATS * len(GAPS), (server, len(theirs))
        for k, gap in enumerate(GAPS):
            pairs = list(zip(ours, theirs))[k * REPEATS:(k + 1) * REPEATS]
            stamp = [{**a, **b} for a, b in pairs]
            out[gap, server] = {name: statistics.median((s[to] - s[since]) * 1e-9
                                                        for s in stamp)
                                for name, since, to in PHASES}
            out[gap, server]['round trip'] = statistics.median(
                (s['received'] - s['asked']) * 1e-9 for s in stamp)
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
        with tempfile.TemporaryDirectory() as folder:
            phases = _round(node, settings, start, goal, outcome, times, folder)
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
    _print_phases(phases)


def _print_phases(phases) -> None:
    print('one more round, both servers stamping each request: p50 [ms] of each phase')
    print(f'{"":>40}' + ''.join(f' {"GetPlan":>8} {"Trigger":>8} {"more":>7}' for _ in GAPS))
    print(f'{"":>40}' + ''.join(f' {_pause(gap):>25}' for gap in GAPS))
    for name in [name for name, _, _ in PHASES] + ['round trip']:
        print(f'{name:>40}' + ''.join(
            f' {phases[gap, "service"][name] * 1e3:8.3f} {phases[gap, "floor"][name] * 1e3:8.3f}'
            f' {(phases[gap, "service"][name] - phases[gap, "floor"][name]) * 1e3:7.3f}'
            for gap in GAPS))
    for gap in GAPS:
        service, floor = phases[gap, 'service'], phases[gap, 'floor']
        ratio = service['round trip'] / floor['round trip']
        bare = (service['round trip'] - service['callback']) / floor['round trip']
        print(f'{_pause(gap)}: round trip / floor {ratio:.2f}x in this round; with a callback '
              f'that took no time {bare:.2f}x (the rest: rclpy and the GetPlan messages)')


if __name__ == '__main__':
    main()
