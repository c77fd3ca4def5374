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

from typing import Callable

from bspline_pnp.robots.model import Robot
import numpy as np


def rk4_step(robot: Robot, q: np.ndarray, qd: np.ndarray, dt: float,
             torque: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
             t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Advance q, qd (n,) by one classical Runge-Kutta step of dt [s].

    The torque is evaluated at each stage, ``torque(t, q, qd) -> (n,)``, so a controller
    inside it sees the state it acts on. Fourth order: over a smooth motion the energy
    error per step is O(dt^5).
    """
    def rate(time, position, velocity):
        return velocity, robot.forward_dynamics(position, velocity, torque(time, position,
                                                                           velocity))

    k1q, k1v = rate(t, q, qd)
    k2q, k2v = rate(t + dt / 2, q + dt / 2 * k1q, qd + dt / 2 * k1v)
    k3q, k3v = rate(t + dt / 2, q + dt / 2 * k2q, qd + dt / 2 * k2v)
    k4q, k4v = rate(t + dt, q + dt * k3q, qd + dt * k3v)
    return (q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))
