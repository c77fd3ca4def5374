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

"""Identification of a 10 s bag: time of ``identify`` against reading the bag alone.

Simulates the EAC on a plant of 23 Hz / 41 Hz (zeta 0.02 / 0.05) with a residual window
that makes the bag 10 s long (1 kHz accelerometer, 0.5 m/s^2 rms noise), then times, in
this process, ``identify`` and a plain pass over the bag's raw messages (the floor).
Usage: ``python bench/bench_identify.py`` (part of ``make bench``).
"""

import os
import tempfile

from benchtools import timed
from bspline_pnp.simulation.settings import build_config, load_values
from bspline_pnp.simulation.vibration import simulate_move
from bspline_pnp.tools.identify import identify
from bspline_pnp.tools.offline_bag import write_run
from rosbags.rosbag2 import Reader


def main():
    """Write the bag, time both, print the figures and the target."""
    values = dict(load_values(), frequency_u=23.0, frequency_v=41.0, damping_u=0.02,
                  damping_v=0.05, residual_window=10.0)
    config = build_config(values, 'bench plant')
    plan, record, summary = simulate_move(config)
    folder = tempfile.mkdtemp()
    bag = os.path.join(folder, 'bag')
    counts = write_run(bag, config.robot, plan, record, summary, 0.5)
    duration = float(record.t[-1])

    def read():
        with Reader(bag) as reader:
            for _ in reader.messages():
                pass

    identified, floor = timed(lambda: identify(bag), 5), timed(read, 5)
    result = identify(bag)
    print(f'bag of {duration:.2f} s, {sum(counts.values())} messages '
          f'({counts["/end_effector_acceleration"]} accelerations at 1 kHz)')
    for mode in result['modes']:
        print(f'  {mode["axis"]:>10}: {mode["frequency"]:.3f} Hz, zeta {mode["damping"]:.4f}')
    print(f'{"identify":>24}  median {identified[0] * 1e3:8.1f} ms  p99 '
          f'{identified[1] * 1e3:8.1f} ms')
    print(f'{"reading the bag (floor)":>24}  median {floor[0] * 1e3:8.1f} ms  p99 '
          f'{floor[1] * 1e3:8.1f} ms')
    print(f'identify / reading: {identified[0] / floor[0]:.1f}x; target: a 10 s bag in under '
          f'1 s: {"met" if identified[0] < 1.0 else "missed"} ({identified[0]:.3f} s)')


if __name__ == '__main__':
    main()
