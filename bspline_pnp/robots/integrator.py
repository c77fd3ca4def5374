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

"""Fixed-step integration of robot dynamics (for the simulator and the dynamics checks)."""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np


def rk4_step(acceleration: Callable[[np.ndarray, np.ndarray], np.ndarray], q: np.ndarray,
             qd: np.ndarray, dt: float,
             first: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
    """Advance q, qd (n,) by one classical Runge-Kutta step of dt [s].

    ``acceleration(q, qd) -> qdd`` is evaluated at the four stages (with the inputs held
    over the step, as a digital drive holds its torque); ``first`` is its value at (q, qd)
    when the caller has it already. Fourth order: over a smooth motion the energy error
    per step is O(dt^5).
    """
    a1 = acceleration(q, qd) if first is None else first
    v2 = qd + 0.5 * dt * a1
    a2 = acceleration(q + 0.5 * dt * qd, v2)
    v3 = qd + 0.5 * dt * a2
    a3 = acceleration(q + 0.5 * dt * v2, v3)
    v4 = qd + dt * a3
    a4 = acceleration(q + dt * v3, v4)
    return (q + dt / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4),
            qd + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4))
