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


"""Benchmark: time to generate a 50-point lambda table on all cores, against one core.

Runs `generate_table` over lambda in [5, 60] with every core, then the same first 10
lambdas on one core, and prints both with the speed-up. Asserts nothing.
"""

import os
import time

from bspline_pnp.motion.optimizer import generate_table, optimize_many
import numpy as np


def main():
    """Run the benchmark and print the figures."""
    cores = os.cpu_count() or 1
    began = time.perf_counter()
    data = generate_table(0.5, 0.5, 5.0, 60.0, count=50, workers=cores, progress=True,
                          command='bench/bench_lut.py')
    parallel = time.perf_counter() - began
    began = time.perf_counter()
    optimize_many(np.linspace(5.0, 60.0, 10), 0.5, 0.5, workers=1, progress=False)
    serial_per_point = (time.perf_counter() - began) / 10
    print(f'50-point table on {cores} cores: {parallel:.1f} s '
          f'({parallel / 50 * 1e3:.0f} ms per lambda)')
    print(f'one core: {serial_per_point * 1e3:.0f} ms per lambda; speed-up '
          f'{serial_per_point * 50 / parallel:.2f}x')
    residuals = data['fit_residuals']
    print(f'cubic fit residuals over [5, 60]: k1 max {residuals["k1_max_abs"]:.4f}, '
          f'k2 max {residuals["k2_max_abs"]:.4f}')


if __name__ == '__main__':
    main()
