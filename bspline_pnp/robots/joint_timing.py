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

r"""Cycle time from joint limits by time scaling (beyond the paper's Eq. 26).

Stretching a move from :math:`T_0` to :math:`T = \sigma T_0` leaves the path and
the joint path :math:`q(\tau)` unchanged and scales the joint velocity by
:math:`1/\sigma`, the acceleration by :math:`1/\sigma^2` and the jerk by
:math:`1/\sigma^3`. The torque is :math:`\tau = M(q)\ddot q + C(q,\dot q)\dot q +
g(q)`, whose first two terms are quadratic in the time derivatives, so
:math:`\tau(\sigma) = \tau_d/\sigma^2 + g` with :math:`\tau_d = \tau(T_0) - g`.
Each sample and joint therefore needs

.. math:: \sigma \ge \frac{|\dot q|}{[\dot q]},\quad \sqrt{\frac{|\ddot q|}{[\ddot q]}},
   \quad \sqrt[3]{\frac{|\dddot q|}{[\dddot q]}},\quad
   \sqrt{\max\Big(\frac{\tau_d}{[\tau] - g}, \frac{-\tau_d}{[\tau] + g}\Big)},

the last one feasible only where gravity alone stays within the limit. The smallest T
is :math:`T_0` times the largest of these over a dense uniform grid in time; each
maximum is refined by the parabola through the grid point and its neighbours, and T is
stretched by a small margin so that a denser re-sampling finds no violation.
"""

from __future__ import annotations

from bspline_pnp.common.errors import JointLimitError
from bspline_pnp.motion.timing import CycleTime
from bspline_pnp.robots.model import JointLimits, JointMotion
import numpy as np


#: Relative stretch of the joint-limit T over the refined grid maximum.
MARGIN = 1e-4


def _refined_max(values: np.ndarray) -> float:
    """Largest value of a uniformly sampled smooth curve, refined by a parabola."""
    k = int(np.argmax(values))
    peak = float(values[k])
    if 0 < k < len(values) - 1:
        left, right = float(values[k - 1]), float(values[k + 1])
        curvature = left - 2.0 * peak + right
        if curvature < 0.0:
            peak -= (right - left) ** 2 / (8.0 * curvature)
    return peak


def joint_cycle_time(motion: JointMotion, dynamic: np.ndarray, gravity: np.ndarray,
                     reference: float, limits: JointLimits) -> CycleTime:
    """Shortest T that keeps every joint limit on a uniform grid of a move of length T0.

    Args:
        motion: Joint motion of the move timed at ``reference`` on a uniform time grid.
        dynamic: tau - g at those samples [N m or N], shape (N, n).
        gravity: g(q) at those samples, shape (N, n).
        reference: T0 of ``motion`` [s].
        limits: The joint limits.

    Returns:
        T, the name of the binding bound (``<joint>.<quantity>``) and every bound [s].

    Raises:
        JointLimitError: Gravity alone exceeds a torque limit at some sample.
    """
    torque_limit = limits.array('torque')
    headroom_up = torque_limit - gravity
    headroom_down = torque_limit + gravity
    bad = np.argwhere((headroom_up <= 0.0) | (headroom_down <= 0.0))
    if bad.size:
        k, j = bad[0]
        raise JointLimitError(limits.names[j], 'torque (gravity alone)', float(gravity[k, j]),
                              f'{torque_limit[j]:.6g}', float(motion.t[k]))
    with np.errstate(divide='ignore'):
        factors = {
            'velocity': np.abs(motion.velocity) / limits.array('velocity'),
            'acceleration': np.sqrt(np.abs(motion.acceleration) / limits.array('acceleration')),
            'jerk': np.cbrt(np.abs(motion.jerk) / limits.array('jerk')),
            'torque': np.sqrt(np.maximum(np.maximum(dynamic / headroom_up,
                                                    -dynamic / headroom_down), 0.0)),
        }
    bounds = {}
    for quantity, factor in factors.items():
        for j, name in enumerate(limits.names):
            if quantity == 'jerk' and limits.joints[j].jerk is None:
                continue
            peak = _refined_max(factor[:, j])
            bounds[f'{name}.{quantity}'] = reference * peak
    binding = max(bounds, key=bounds.get)
    return CycleTime(bounds[binding] * (1.0 + MARGIN), binding, bounds)
