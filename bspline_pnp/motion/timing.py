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


r"""Cycle time T from the Cartesian limits (the paper, Eqs. 24-26, plus a jerk limit).

With :math:`\mathbf{r}(t) = \mathbf{r}(\tau T)`, the r-th time derivative scales as
:math:`T^{-r}`, so for the peaks :math:`V, A, J` of the norms of the derivatives with
respect to tau (in metres),

.. math:: T \ge \max\Big(\frac{V}{[v]},\ \sqrt{\frac{A}{[a]}},\ \sqrt[3]{\frac{J}{[j]}}\Big),

which is Eq. 26 (:math:`V = b\,v_{max}`, :math:`A = b\,a_{max}`) with the optional
jerk bound :math:`T \ge (j_{max} b / [j])^{1/3}`. Yaw limits, where given, bound T
in the same way. The largest bound sets T and is reported by name.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Optional

from bspline_pnp.common.errors import require_positive
import numpy as np


#: T is stretched by this relative margin so that rounding never puts a peak
#: above its limit.
MARGIN = 1e-9


#: The fields of ``CartesianLimits`` and the names of their bounds on T (``cycle_time``).
LIMIT_FIELDS = ('v_max', 'a_max', 'j_max', 'yaw_rate_max', 'yaw_acc_max')
BOUND_NAMES = ('velocity', 'acceleration', 'jerk', 'yaw_rate', 'yaw_acceleration')


@dataclass(frozen=True)
class CartesianLimits:
    """Movement capacity of the end-effector ([v], [a] of the paper) and options.

    Attributes:
        v_max: Speed limit [m/s].
        a_max: Acceleration limit [m/s^2].
        j_max: Optional jerk limit [m/s^3].
        yaw_rate_max: Optional yaw rate limit [rad/s].
        yaw_acc_max: Optional yaw acceleration limit [rad/s^2].
    """

    v_max: float
    a_max: float
    j_max: Optional[float] = None
    yaw_rate_max: Optional[float] = None
    yaw_acc_max: Optional[float] = None

    def __post_init__(self):
        """Validate every limit: finite and strictly positive where given."""
        for name in LIMIT_FIELDS:
            value = getattr(self, name)
            if value is not None or name in ('v_max', 'a_max'):
                object.__setattr__(self, name, require_positive(f'limits.{name}', value))

    @functools.cached_property
    def values(self) -> np.ndarray:
        """The limits in ``LIMIT_FIELDS`` order, nan where not given (read-only, made once)."""
        out = np.array([math.nan if getattr(self, name) is None else getattr(self, name)
                        for name in LIMIT_FIELDS])
        out.setflags(write=False)
        return out

    @functools.cached_property
    def bounded(self) -> tuple[tuple[int, str], ...]:
        """(index, bound name) of each limit given, in ``LIMIT_FIELDS`` order (made once)."""
        return tuple((i, BOUND_NAMES[i]) for i, name in enumerate(LIMIT_FIELDS)
                     if getattr(self, name) is not None)


#: The paper's EAC limits, Section 4: [v] = 10 m/s, [a] = 160 m/s^2.
PAPER_LIMITS = CartesianLimits(v_max=10.0, a_max=160.0)


@dataclass(frozen=True)
class CycleTime:
    """The cycle time and every bound that was considered.

    Attributes:
        T: Cycle time [s].
        binding_limit: Name of the bound that set T ('velocity', 'acceleration',
            'jerk', 'yaw_rate', 'yaw_acceleration'), or 'none' for no motion.
        bounds: Each considered bound on T [s] by name.
    """

    T: float
    binding_limit: str
    bounds: dict


def cycle_time(peaks: tuple[float, float, float], yaw_peaks: tuple[float, float],
               limits: CartesianLimits) -> CycleTime:
    """Shortest T that keeps every peak within its limit (Eq. 26 and extensions).

    Args:
        peaks: Peaks of ||d^r r / d tau^r|| for r = 1, 2, 3 [m].
        yaw_peaks: Peaks of |d^r yaw / d tau^r| for r = 1, 2 [rad].
        limits: The limits.
    """
    bounds = {'velocity': float(peaks[0]) / limits.v_max,
              'acceleration': math.sqrt(float(peaks[1]) / limits.a_max)}
    if limits.j_max is not None:
        bounds['jerk'] = (float(peaks[2]) / limits.j_max) ** (1.0 / 3.0)
    if limits.yaw_rate_max is not None:
        bounds['yaw_rate'] = float(yaw_peaks[0]) / limits.yaw_rate_max
    if limits.yaw_acc_max is not None:
        bounds['yaw_acceleration'] = math.sqrt(float(yaw_peaks[1]) / limits.yaw_acc_max)
    binding = max(bounds, key=bounds.get)
    if bounds[binding] <= 0.0:
        return CycleTime(0.0, 'none', bounds)
    return CycleTime(bounds[binding] * (1.0 + MARGIN), binding, bounds)


#: First-step guess of d need / d x for a shaped move whose own is not known (its need
#: grows by about a tenth of its duration's growth on the Delta's benchmark moves).
NEED_SLOPE = 0.1


def need_slope(trials: list, x: float, default: float = NEED_SLOPE) -> float:
    """Estimate d need / d x near x from a search's (x, need) pairs, in [0, 0.5].

    The two trials closest to x give it; the need of a Cartesian timing and of a joint
    timing of the same shaped move grow alike (both follow its acceleration peaks), so
    the joint search starts from the Cartesian one's slope.
    """
    near = sorted(trials, key=lambda pair: abs(pair[0] - x))[:2]
    if len(near) < 2 or abs(near[0][0] - near[1][0]) <= 1e-12 * x:
        return default
    slope = (near[0][1] - near[1][1]) / (near[0][0] - near[1][0])
    return min(max(slope, 0.0), 0.5)


def shortest_feasible(evaluate, start: float, tolerance: float, steps: int,
                      known: Optional[tuple] = None, slope: float = NEED_SLOPE):
    """Find the shortest duration x a shape built for x allows (secant steps on need - x).

    For motions whose shape depends on their duration (a shaped move): ``evaluate(x)``
    builds the motion for duration x and returns (need, payload), need being the shortest
    duration its peaks allow. x is feasible when need <= x. The steps aim a little inside
    the feasible side (x - need = tolerance x / 2) and stop once a feasible x is within
    ``tolerance`` (relative) of its need. ``known`` = (x, need) of an evaluation made
    already (not feasible, or not kept) seeds the first secant step; without it the
    first step assumes d need / d x = ``slope``.

    Returns:
        (x, payload) of the shortest feasible x seen, or None if none was.
    """
    best = None
    previous = None if known is None else (known[0], known[1] - known[0])
    x = start
    for _ in range(steps):
        need, payload = evaluate(x)
        residual = need - x
        if residual <= 1e-12 * x and (best is None or x < best[0]):
            best = (x, payload)
            if -residual <= tolerance * x:
                break
        target = residual + 0.5 * tolerance * x  # zero a little inside the feasible side
        step = target / (1.0 - slope)  # the first step: need - x falls by 1 - slope per x
        if previous is not None and x != previous[0]:
            secant = (residual - previous[1]) / (x - previous[0])  # of h(x) = need - x
            if secant < -0.1:  # h falls with x: a secant step on h
                step = target / -secant
        previous = (x, residual)
        x = max(x + step, 0.5 * x)
    return best
