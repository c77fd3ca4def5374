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

"""Every compiled kernel a plan and the simulation use, loaded at once (compiled once).

numba compiles the kernels on their first use after an install and caches them; later
starts load them from the cache. ``warm_up`` does that before a node serves, and
``bspline-pnp warm-up`` lets an installer do it once, so that no first request waits.
"""

from __future__ import annotations

import time

from bspline_pnp.motion import planner
from bspline_pnp.robots import delta_kernels, joint_timing, sample_kernels, thinning
from bspline_pnp.robots.delta import DeltaRobot
from bspline_pnp.robots.model import Robot

#: Measured on this project's 2-core machine (``NUMBA_CACHE_DIR`` empty, then filled) [s]:
#: the first start of a Delta and of a serial arm (whose chain kernels come on top).
FIRST_START = {'delta': 45.0, 'serial': 120.0}
LATER_START = 3.0


def loading(robot: Robot) -> str:
    """Return the line a node logs before it loads the kernels of ``robot``."""
    kind = 'delta' if isinstance(robot, DeltaRobot) else 'serial'
    return (f'loading the planning kernels (compiled on the first start after an install '
            f'only: about {FIRST_START[kind]:.0f} s for a {kind} robot on a 2-core machine; '
            f'later starts about {LATER_START:g} s; `bspline-pnp warm-up` does it ahead)')


def warm_up(robot: Robot) -> float:
    """Load, or compile and cache, the kernels of the planner, of ``robot`` and of the simulator.

    Returns:
        The wall time it took [s].
    """
    began = time.perf_counter()
    planner.warm_up()
    joint_timing.warm_up()
    sample_kernels.warm_up()
    thinning.warm_up()
    delta_kernels.warm_up()
    robot.warm_up()
    return time.perf_counter() - began
