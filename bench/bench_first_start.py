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

"""Benchmark: the first start after an install (kernels compiled) against a later one.

Runs ``bspline-pnp warm-up --robot NAME`` in a fresh process with an empty
``NUMBA_CACHE_DIR`` (what the first start of a node does before it serves), then again with
the cache it left (every later start), for the Delta and the SCARA. Prints the wall times,
their ratio, and the estimates the node's log line states (``robots/kernels.py``
FIRST_START, LATER_START). Prints; asserts nothing.
"""

import os
import subprocess
import sys
import tempfile
import time

from bspline_pnp.robots import kernels


def _warm_up(robot: str, cache: str) -> float:
    began = time.perf_counter()
    subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', 'warm-up', '--robot', robot],
                   check=True, stdout=subprocess.DEVNULL,
                   env=dict(os.environ, NUMBA_CACHE_DIR=cache))
    return time.perf_counter() - began


def main() -> int:
    """Run the benchmark; return 0."""
    print('first start (empty kernel cache) and a later start (cached), '
          '`bspline-pnp warm-up --robot NAME` in a fresh process:')
    for robot, kind in (('delta', 'delta'), ('scara', 'serial')):
        with tempfile.TemporaryDirectory() as cache:
            first = _warm_up(robot, cache)
            later = _warm_up(robot, cache)
        print(f'  {robot}: first {first:.1f} s (the log line says about '
              f'{kernels.FIRST_START[kind]:.0f} s), later {later:.1f} s (says about '
              f'{kernels.LATER_START:g} s); first / later {first / later:.0f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
