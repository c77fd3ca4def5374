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


"""Benchmark: Cartesian plan time of the EAC at 1 kHz against two peers in the same run.

(a) scipy make_interp_spline of degree 5 through the same five via points (zero velocity
and acceleration at both ends; a quintic interpolant admits only two conditions per end),
evaluated for position to jerk at the same samples; (b) ruckig computing a 3-DOF
rest-to-rest trajectory over the same distance and sampling it at the same rate. Then the
growth of the plan time from 100 to 100,000 samples. Prints ratios; asserts nothing.
"""

from benchtools import timed, timed_together
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
import numpy as np
import ruckig
from scipy.interpolate import make_interp_spline

REPEATS = 400
#: Issue 25's target: the Cartesian plan at most half of ruckig's trajectory with sampling.
RUCKIG_RATIO_TARGET = 0.5
START, GOAL, HEIGHT = (0.0, 0.0, 0.0), (0.7, 0.0, 0.0), 0.025


def main():
    """Run the benchmark and print the table."""
    reference = plan(START, GOAL, HEIGHT, PAPER_LIMITS, period=1e-3)
    t = reference.samples.t
    via_t, via_p = reference.via_times, reference.via_points
    zero = np.zeros(3)

    def ours():
        plan(START, GOAL, HEIGHT, PAPER_LIMITS, period=1e-3)

    def scipy_spline():
        spline = make_interp_spline(via_t, via_p, k=5, bc_type=(
            [(1, zero), (2, zero)], [(1, zero), (2, zero)]))
        return [spline(t, nu) for nu in range(4)]

    def ruckig_3dof():
        parameters = ruckig.InputParameter(3)
        parameters.current_position = list(START)
        parameters.target_position = list(GOAL)
        parameters.max_velocity = [PAPER_LIMITS.v_max] * 3
        parameters.max_acceleration = [PAPER_LIMITS.a_max] * 3
        parameters.max_jerk = [reference.peaks[2]] * 3
        trajectory = ruckig.Trajectory(3)
        ruckig.Ruckig(3).calculate(parameters, trajectory)
        return [trajectory.at_time(float(x)) for x in np.arange(0.0, trajectory.duration, 1e-3)]

    names = ('bspline_pnp plan', '(a) scipy make_interp_spline k=5',
             '(b) ruckig 3-DOF + sampling')
    rows = list(zip(names, timed_together((ours, scipy_spline, ruckig_3dof), REPEATS)))
    base = rows[0][1][0]
    print(f'EAC plan at 1 kHz ({t.size} samples), {REPEATS} runs each, in turns of 10')
    print(f'{"method":>34} {"median [us]":>12} {"p99 [us]":>10} {"median / ours":>14}')
    for name, (median, p99) in rows:
        print(f'{name:>34} {median * 1e6:12.1f} {p99 * 1e6:10.1f} {median / base:14.2f}')
    print('\nGrowth with the number of samples (period = T / (N - 1))')
    print(f'{"samples":>10} {"median [ms]":>12} {"per sample [ns]":>16}')
    for count in (100, 1_000, 10_000, 100_000):
        period = reference.T / (count - 1) * (1 + 1e-12)
        median, _ = timed(lambda: plan(START, GOAL, HEIGHT, PAPER_LIMITS, period=period),
                          repeats=max(10, 20_000 // count))
        print(f'{count:>10} {median * 1e3:12.3f} {median / count * 1e9:16.1f}')
    ratio = base / rows[2][1][0]
    print(f'\ntarget: our plan / ruckig with sampling {ratio:.2f}x (at most '
          f'{RUCKIG_RATIO_TARGET:g}x: {"met" if ratio <= RUCKIG_RATIO_TARGET else "NOT met"})')


if __name__ == '__main__':
    main()
