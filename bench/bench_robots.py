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

For each built-in robot and a 6-DOF arm (the UR5-like chain of the tests, a pose task):
the Cartesian plan of its reference move sampled at 1 kHz; then IK, joint derivatives
and inverse dynamics of those samples (``Robot.joint_samples``, limit checks included);
then the whole robot plan with the joint-limit T (``plan_for_robot``, policy 'both').
Serial chains are also timed at exactly 250 samples. The plan, the joint samples and the
robot plan are timed in turns (``timed_together``), so that a slow spell of the machine
falls on all three. Prints medians, p99s, ratios to the Cartesian plan of the same run and
the targets; asserts nothing.
"""

import os
import sys
import tempfile

from benchtools import timed, timed_together
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.model import cartesian_trajectory
from bspline_pnp.robots.plan import plan_for_robot
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))
from helpers import serial_arm  # noqa: E402, I100 - the tests' 6-DOF arm

REPEATS = 200
#: Issue 25's targets: the SCARA's IK + derivatives + inverse dynamics at most 20x its
#: Cartesian plan, its robot plan at most 5 ms.
JOINTS_RATIO_TARGET = 20.0
ROBOT_PLAN_TARGET = 5e-3


def _row(name, samples, stats, base):
    median, p99 = stats
    print(f'{name:>40} {samples:>8} {median * 1e3:11.3f} {p99 * 1e3:9.3f} '
          f'{median / base:10.2f}')


def _robots(folder):
    """(robot, limits, move args, rotations) of each robot benchmarked."""
    out = []
    for name, limits in (('delta', PAPER_LIMITS), ('scara', CartesianLimits(3.0, 30.0))):
        robot = load_robot(name)
        move = robot.reference_move
        out.append((robot, limits, (move['start'], move['goal'], move['height']), (None, None)))
    arm = serial_arm(folder, 6)
    goal = arm.home + np.array([0.6, -0.1, 0.1, 0.3, -0.2, 0.4])
    (p0, p1), (r0, r1) = arm.forward_kinematics(np.stack([arm.home, goal]))
    out.append((arm, CartesianLimits(1.0, 5.0), (p0, p1, 0.05), (r0, r1)))
    return out


def main():
    """Run the benchmark and print one table per robot, then the targets."""
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        for robot, limits, move, rotations in _robots(folder):
            args = (*move, limits)
            cartesian = plan(*args, period=1e-3)
            trajectory = cartesian_trajectory(cartesian.samples, *rotations)
            options = {'period': 1e-3, 'rotation_start': rotations[0],
                       'rotation_goal': rotations[1]}
            base, joints, full = timed_together((
                lambda: plan(*args, period=1e-3),
                lambda: robot.joint_samples(trajectory, check=False),
                lambda: plan_for_robot(robot, *args, **options)), REPEATS // 2)
            print(f'\n{robot.name}: reference move, T = {cartesian.T:.4f} s (Eq. 26), '
                  f'{REPEATS // 2} runs each, in turns of 10')
            print(f'{"step":>40} {"samples":>8} {"median[ms]":>11} {"p99[ms]":>9} '
                  f'{"/ plan":>10}')
            count = cartesian.samples.t.size
            _row('Cartesian plan at 1 kHz', count, base, base[0])
            _row('IK + derivatives + inverse dynamics', count, joints, base[0])
            _row('robot plan with joint-limit T',
                 plan_for_robot(robot, *args, **options).joints.t.size, full, base[0])
            if robot.name != 'delta_default':
                fixed = plan(*args, period=cartesian.T / 249 * (1 + 1e-12))
                fixed_trajectory = cartesian_trajectory(fixed.samples, *rotations)
                stats = timed(lambda: robot.joint_samples(fixed_trajectory, check=False),
                              REPEATS)
                _row('IK + derivatives + inverse dynamics', fixed.samples.t.size, stats,
                     base[0])
            results[robot.name] = (joints[0] / base[0], full[0])
    ratio, robot_plan = results['scara_default']
    print(f'\ntargets: SCARA IK + derivatives + inverse dynamics / its Cartesian plan '
          f'{ratio:.1f}x (at most {JOINTS_RATIO_TARGET:g}x: '
          f'{"met" if ratio <= JOINTS_RATIO_TARGET else "NOT met"}); SCARA robot plan '
          f'{robot_plan * 1e3:.2f} ms (at most {ROBOT_PLAN_TARGET * 1e3:g} ms: '
          f'{"met" if robot_plan <= ROBOT_PLAN_TARGET else "NOT met"}); 6-DOF arm '
          f'{results["arm6"][0]:.1f}x, robot plan {results["arm6"][1] * 1e3:.2f} ms')


if __name__ == '__main__':
    main()
