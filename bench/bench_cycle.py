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

"""Benchmark: a 10-move pick-and-place cycle back to back against one move at a time.

Starts the bring-up (default Delta in simulation, real time; the planner's dwell 0.1 s)
and runs the demo's cycle alternately one move at a time (each request sent once the one
before is reported executed and the gripper has had its dwell) and back to back (every
request at once), ROUNDS times each.
Prints the median wall time from the first request to the last outcome, the picks per
minute (two moves a pick), the planned time (the moves' T and the dwells) and the ratio.
Run it in a private network namespace (``make bench`` does). Prints; asserts nothing.
"""

import statistics
import subprocess
import sys
import tempfile

from bspline_pnp.ros.client import PlanClient
from bspline_pnp.tools.demo import CYCLE, DWELL, run_cycle
import rclpy

ROUNDS = 3


def main() -> int:
    """Run the benchmark; return 0."""
    with tempfile.TemporaryDirectory() as folder:
        planner = f'{folder}/planner.yaml'
        with open(planner, 'w') as out:
            out.write(f'planner_node:\n  ros__parameters:\n    dwell: {DWELL}\n')
        cell = subprocess.Popen([sys.executable, '-m', 'bspline_pnp.tools.cli', 'bringup',
                                 '--planner-config', planner], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        rclpy.init()
        client = PlanClient()
        try:
            if not client.robot_publishes_state(120.0, known=True) or \
                    not client.client.wait_for_service(timeout_sec=60.0):
                print('bench_cycle: the cell did not come up')
                return 1
            times = {False: [], True: []}
            planned = []
            for _ in range(ROUNDS):
                for back_to_back in (False, True):
                    run = run_cycle(client, CYCLE, back_to_back)
                    if set(run['outcomes']) != {'executed'}:
                        print(f'bench_cycle: not all executed: {run["outcomes"]}')
                    times[back_to_back].append(run['time'])
                    planned.append(sum(run['T']) + DWELL * (len(CYCLE) - 1))
        finally:
            client.destroy()
            rclpy.try_shutdown()
            cell.send_signal(2)
            cell.wait(timeout=30)
    one, both = (statistics.median(times[k]) for k in (False, True))
    picks = len(CYCLE) / 2
    print(f'{len(CYCLE)}-move cycle, dwell {DWELL:g} s, median of {ROUNDS} rounds, first request '
          'to last outcome:')
    print(f'  planned (T and dwells)  {statistics.median(planned):7.3f} s')
    print(f'  back to back            {both:7.3f} s  {picks / both * 60:6.1f} picks/min')
    print(f'  one at a time           {one:7.3f} s  {picks / one * 60:6.1f} picks/min')
    print(f'  one at a time / back to back: {one / both:.2f}x; idle per move one at a time: '
          f'{(one - both) / (len(CYCLE) - 1) * 1e3:.0f} ms')
    return 0


if __name__ == '__main__':
    sys.exit(main())
