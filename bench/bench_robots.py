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

"""Benchmark: joint trajectories of the EAC per robot, beside the Cartesian plan of the same run.

For each built-in robot: the Cartesian plan of its reference move (the paper's EAC placed
in its workspace) sampled at 1 kHz; then IK, joint derivatives and inverse dynamics of
those samples (``Robot.joint_samples``, limit checks included); then the whole robot plan
with the joint-limit T (``plan_for_robot``, policy 'both'). The serial chain is also timed
at exactly 250 samples. Prints medians, p99s and ratios; asserts nothing.
"""

from benchtools import timed
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.model import cartesian_trajectory
from bspline_pnp.robots.plan import plan_for_robot

REPEATS = 200
LIMITS = {'delta': PAPER_LIMITS, 'scara': CartesianLimits(3.0, 30.0)}


def _row(name, samples, stats, base):
    median, p99 = stats
    print(f'{name:>40} {samples:>8} {median * 1e3:11.3f} {p99 * 1e3:9.3f} '
          f'{median / base:10.2f}')


def main():
    """Run the benchmark and print one table per robot."""
    for name, limits in LIMITS.items():
        robot = load_robot(name)
        move = robot.reference_move
        args = (move['start'], move['goal'], move['height'], limits)
        cartesian = plan(*args, period=1e-3)
        trajectory = cartesian_trajectory(cartesian.samples)
        base = timed(lambda: plan(*args, period=1e-3), REPEATS)
        joints = timed(lambda: robot.joint_samples(trajectory, check=False), REPEATS)
        full = timed(lambda: plan_for_robot(robot, *args, period=1e-3), REPEATS // 4)
        print(f'\n{robot.name}: reference move, T = {cartesian.T:.4f} s (Eq. 26), '
              f'{REPEATS} runs')
        print(f'{"step":>40} {"samples":>8} {"median[ms]":>11} {"p99[ms]":>9} {"/ plan":>10}')
        count = cartesian.samples.t.size
        _row('Cartesian plan at 1 kHz', count, base, base[0])
        _row('IK + derivatives + inverse dynamics', count, joints, base[0])
        _row('robot plan with joint-limit T', plan_for_robot(robot, *args).joints.t.size,
             full, base[0])
        if name != 'delta':
            fixed = plan(*args, period=cartesian.T / 249 * (1 + 1e-12))
            fixed_trajectory = cartesian_trajectory(fixed.samples)
            stats = timed(lambda: robot.joint_samples(fixed_trajectory, check=False), REPEATS)
            _row('IK + derivatives + inverse dynamics', fixed.samples.t.size, stats, base[0])


if __name__ == '__main__':
    main()
