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

import math

from bspline_pnp.common.errors import JointLimitError
from bspline_pnp.motion.timing import CycleTime
from bspline_pnp.robots.model import JointLimits, JointMotion
import numba
import numpy as np


#: Relative stretch of the joint-limit T over the refined grid maximum.
MARGIN = 1e-4


@numba.njit(cache=True, error_model='numpy', inline='always')
def _measure(values, gravity, k, j, limit, kind):
    """Return what orders the samples of one joint by their stretch.

    That is |x| / limit, or for torque (kind 3) the larger of the squared stretches the
    torque less gravity needs either way (at least 0).
    """
    if kind < 3:
        return abs(values[k, j]) / limit
    return max(values[k, j] / (limit - gravity[k, j]), -values[k, j] / (limit + gravity[k, j]),
               0.0)


@numba.njit(cache=True, error_model='numpy', inline='always')
def _stretch(measure, kind):
    """Return the stretch of a measure: itself (velocity), its cube root (jerk), else its root."""
    if kind == 0:
        return measure
    if kind == 2:
        return np.cbrt(measure)
    return math.sqrt(measure)


@numba.njit(cache=True, error_model='numpy')
def _refined(values, gravity, limits, kind, out):
    """Column maxima of the stretches of one quantity, each refined by a parabola, into out.

    The stretch grows with the measure, so the largest is found on the measures and only
    it and its neighbours are stretched.
    """
    count, n = values.shape
    for j in range(n):
        limit = limits[kind, j]
        k, best = 0, _measure(values, gravity, 0, j, limit, kind)
        for i in range(1, count):
            measure = _measure(values, gravity, i, j, limit, kind)
            if measure > best:
                k, best = i, measure
        peak = _stretch(best, kind)
        if 0 < k < count - 1:
            left = _stretch(_measure(values, gravity, k - 1, j, limit, kind), kind)
            right = _stretch(_measure(values, gravity, k + 1, j, limit, kind), kind)
            curvature = left - 2.0 * peak + right
            if curvature < 0.0:
                peak -= (right - left) ** 2 / (8.0 * curvature)
        out[kind, j] = peak


@numba.njit(cache=True, error_model='numpy')
def scaling_peaks(velocity, acceleration, jerk, dynamic, gravity, limits, out):
    """Largest stretch each joint needs per quantity (velocity, acceleration, jerk, torque).

    ``limits`` (4, n) holds the velocity, acceleration, jerk and torque limits; ``out``
    (4, n) receives the refined maxima. Returns the flat index k n + j of the first sample
    where gravity alone reaches a torque limit, or -1.
    """
    count, n = velocity.shape
    for k in range(count):
        for j in range(n):
            if (limits[3, j] - gravity[k, j] <= 0.0) or (limits[3, j] + gravity[k, j] <= 0.0):
                return k * n + j
    _refined(velocity, gravity, limits, 0, out)
    _refined(acceleration, gravity, limits, 1, out)
    _refined(jerk, gravity, limits, 2, out)
    _refined(dynamic, gravity, limits, 3, out)
    return -1


QUANTITIES = ('velocity', 'acceleration', 'jerk', 'torque')


def _make_table(limits: JointLimits) -> tuple[np.ndarray, tuple]:
    """Return the limits (4, n) by quantity and the bound name of each entry (None: no limit)."""
    table = np.array([limits.array(quantity) for quantity in QUANTITIES])
    table.setflags(write=False)
    names = tuple(None if quantity == 'jerk' and joint.jerk is None else
                  f'{joint.name}.{quantity}'
                  for quantity in QUANTITIES for joint in limits.joints)
    return table, names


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
    table = limit_table(limits)
    peaks = np.empty_like(table)
    arrays = (motion.velocity, motion.acceleration, motion.jerk, dynamic, gravity)
    bad = scaling_peaks(*(np.ascontiguousarray(a, dtype=float) for a in arrays), table,
                        peaks)
    if bad >= 0:
        k, j = divmod(bad, table.shape[1])
        raise JointLimitError(limits.names[j], 'torque (gravity alone)', float(gravity[k, j]),
                              f'{table[3, j]:.6g}', float(motion.t[k]))
    return cycle_time_of_peaks(peaks, reference, limits)


def limit_table(limits: JointLimits) -> np.ndarray:
    """Return the limits (4, n) ``scaling_peaks`` takes: velocity, acceleration, jerk, torque."""
    return limits.derived('joint timing', _make_table)[0]


def cycle_time_of_peaks(peaks: np.ndarray, reference: float, limits: JointLimits) -> CycleTime:
    """Return the joint-limit CycleTime of the stretches ``scaling_peaks`` found for T0."""
    names = limits.derived('joint timing', _make_table)[1]
    bounds = {name: reference * peak for name, peak in zip(names, peaks.ravel().tolist())
              if name is not None}
    binding = max(bounds, key=bounds.get)
    return CycleTime(bounds[binding] * (1.0 + MARGIN), binding, bounds)


def warm_up() -> None:
    """Compile (or load from numba's cache) the time-scaling kernels for float64 samples."""
    ones = np.ones((3, 2))
    scaling_peaks(ones, ones, ones, ones, 0.0 * ones, np.full((4, 2), 10.0), np.empty((4, 2)))
