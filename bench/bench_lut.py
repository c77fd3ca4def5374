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


"""Benchmark: the look-up of k1*, k2*, and making a table, against peers in the same run.

1. One look-up in the default node table against the paper's cubic (Eq. 23) and against
   numpy's ``interp`` on the same nodes, at lambdas spread over [0, 1000].
2. The EAC plan at 1 kHz with the default table against the same plan with the paper's.
3. A 40-node table on all cores against the per-node time on one core.
Prints ratios; asserts nothing.
"""

import os
import time

from benchtools import timed
from bspline_pnp.motion.lookup import default_table, paper_table
from bspline_pnp.motion.optimizer import generate_node_table, node_lambdas, optimize_many
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
import numpy as np

LOOKUPS = 10_000
EAC = ((0.0, 0.0, 0.0), (0.7, 0.0, 0.0), 0.025)


def main():
    """Run the benchmark and print the figures."""
    table, paper = default_table(), paper_table()
    lams = np.expm1(np.random.default_rng(1).uniform(0.0, np.log1p(1000.0), LOOKUPS)).tolist()
    inside = [5.0 + 37.0 * (lam / 1000.0) for lam in lams]
    x = np.linspace(0.0, np.log1p(table.lambda_max), len(table.k1))
    k1, k2 = np.array(table.k1), np.array(table.k2)

    def ours():
        for lam in lams:
            table(lam)

    def cubic():
        for lam in inside:
            paper(lam)

    def numpy_interp():
        for lam in lams:
            xi = np.log1p(lam)
            np.interp(xi, x, k1), np.interp(xi, x, k2)

    rows = [('default node table', timed(ours, 20)), ('paper cubic (Eq. 23)', timed(cubic, 20)),
            ('numpy.interp, same nodes', timed(numpy_interp, 20))]
    base = rows[0][1][0]
    print(f'one look-up (mean of {LOOKUPS} per run, median of 20 runs)')
    for name, (median, _) in rows:
        print(f'{name:>28} {median / LOOKUPS * 1e6:8.2f} us  x{median / base:5.2f}')
    default_plan = timed(lambda: plan(*EAC, PAPER_LIMITS), 300)[0]
    paper_plan = timed(lambda: plan(*EAC, PAPER_LIMITS, table=paper), 300)[0]
    print(f'EAC plan at 1 kHz: default table {default_plan * 1e6:.0f} us, paper table '
          f'{paper_plan * 1e6:.0f} us (default / paper {default_plan / paper_plan:.3f})')
    cores = os.cpu_count() or 1
    began = time.perf_counter()
    generate_node_table(0.5, 0.5, 1000.0, 40, workers=cores, progress=False, checks=1)
    parallel = time.perf_counter() - began
    began = time.perf_counter()
    optimize_many(node_lambdas(1000.0, 40)[::8], 0.5, 0.5, workers=1, progress=False)
    per_node = (time.perf_counter() - began) / 5
    print(f'40-node table with 39 checks on {cores} cores: {parallel:.1f} s; one optimization '
          f'on one core: {per_node * 1e3:.0f} ms; the shipped table (240 nodes, 717 checks) '
          f"took {table.data['made_by']['seconds']} s on {table.data['made_by']['cores']} cores")


if __name__ == '__main__':
    main()
