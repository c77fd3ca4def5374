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

"""Compiled (numba) passes over joint samples: the branch and limit checks, and the jerk.

``model.check_branch`` and ``model.check_limits`` run several times in every plan; in
NumPy each costs tens of microseconds of array operations. ``first_flip``, ``outside``
and ``beyond`` answer whether a sample fails, in the same floating-point operations as
the NumPy forms, so that those run only to name a failure (the error is unchanged).
``derivative`` is NumPy's second-order ``gradient`` along the samples and ``unwrap``
NumPy's ``unwrap``, bit for bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model='numpy')


def frozen(array: np.ndarray, dtype=float) -> np.ndarray:
    """Return a C-contiguous, read-only view (or copy) of an input of the kernels.

    numba compiles a kernel once per argument type, and read-only is part of the type: a
    plan's samples are read-only, a caller's arrays usually not. Every input goes through
    here (outputs stay writable), so that the kernels ``warm_up`` compiles are the ones a
    request calls, whatever the caller passed.
    """
    if (type(array) is np.ndarray and not array.flags.writeable
            and array.flags.c_contiguous and array.dtype == dtype):
        return array  # already what a kernel takes (a plan's samples are)
    out = np.ascontiguousarray(array, dtype=dtype).view()
    out.flags.writeable = False
    return out


@_jit
def first_flip(t, q, qd, qdd, tolerance, relative, max_step, found):
    """First sample and joint whose change q[k + 1] - q[k] its motion does not explain.

    The predicted change is ``dt / 2 (qd[k] + qd[k + 1]) + dt^2 / 12 (qdd[k] - qdd[k +
    1])``, allowed to miss by ``tolerance + relative |step|`` (``model.check_branch``).
    Samples further apart than ``max_step`` anywhere: nothing is compared.

    Returns:
        k n + j of the first (in sample, then joint order) pair that misses, or -1;
        ``found`` (2,) then holds the miss and its allowance.
    """
    count, n = q.shape
    for k in range(count - 1):
        if t[k + 1] - t[k] > max_step:
            return -1
    for k in range(count - 1):
        dt = t[k + 1] - t[k]
        half, twelfth = dt * 0.5, dt * dt / 12.0
        for j in range(n):
            step = half * (qd[k + 1, j] + qd[k, j]) + twelfth * (qdd[k, j] - qdd[k + 1, j])
            miss = abs((q[k + 1, j] - q[k, j]) - step)
            allowed = tolerance + relative * abs(step)
            if miss > allowed:
                found[0], found[1] = miss, allowed
                return k * n + j
    return -1


@_jit
def outside(values, low, high):
    """Whether any values[k, j] (N, n) is below low[j] or above high[j]."""
    count, n = values.shape
    for k in range(count):
        for j in range(n):
            if values[k, j] < low[j] or values[k, j] > high[j]:
                return True
    return False


@_jit
def beyond(values, bound):
    """Whether any |values[k, j]| / bound[j] exceeds 1 (values (N, n), bound (n,) > 0)."""
    count, n = values.shape
    for k in range(count):
        for j in range(n):
            if abs(values[k, j]) / bound[j] > 1.0:
                return True
    return False


@_jit
def derivative(t, y, out):
    """Set out to the derivative of y (N, n) over the times t (N,), N >= 3, as ``np.gradient``.

    Second-order central differences inside and one-sided ones at both ends
    (``edge_order=2``), in NumPy's arithmetic for uniform and for uneven spacing.
    """
    count, n = y.shape
    step = t[1] - t[0]
    uniform = True
    for k in range(1, count - 1):
        if t[k + 1] - t[k] != step:
            uniform = False
            break
    for k in range(1, count - 1):
        if uniform:
            for j in range(n):
                out[k, j] = (y[k + 1, j] - y[k - 1, j]) / (2.0 * step)
            continue
        d1, d2 = t[k] - t[k - 1], t[k + 1] - t[k]
        a, b, c = -d2 / (d1 * (d1 + d2)), (d2 - d1) / (d1 * d2), d1 / (d2 * (d1 + d2))
        for j in range(n):
            out[k, j] = a * y[k - 1, j] + b * y[k, j] + c * y[k + 1, j]
    if uniform:
        first = (-1.5 / step, 2.0 / step, -0.5 / step)
        last = (0.5 / step, -2.0 / step, 1.5 / step)
    else:
        d1, d2 = t[1] - t[0], t[2] - t[1]
        first = (-(2.0 * d1 + d2) / (d1 * (d1 + d2)), (d1 + d2) / (d1 * d2),
                 -d1 / (d2 * (d1 + d2)))
        d1, d2 = t[count - 2] - t[count - 3], t[count - 1] - t[count - 2]
        last = (d2 / (d1 * (d1 + d2)), -(d2 + d1) / (d1 * d2),
                (2.0 * d2 + d1) / (d2 * (d1 + d2)))
    for j in range(n):
        out[0, j] = first[0] * y[0, j] + first[1] * y[1, j] + first[2] * y[2, j]
        out[count - 1, j] = (last[0] * y[count - 3, j] + last[1] * y[count - 2, j]
                             + last[2] * y[count - 1, j])


@_jit
def unwrap(angles, out):
    """Set out (N,) to the angles (N,) [rad] unwrapped along the samples, as ``np.unwrap``.

    A step of more than pi is taken the short way round (by a multiple of 2 pi; a step of
    exactly pi keeps its sign), in NumPy's arithmetic.
    """
    total = 0.0
    out[0] = angles[0]
    for k in range(1, angles.shape[0]):
        step = angles[k] - angles[k - 1]
        wrapped = (step + math.pi) % (2.0 * math.pi) - math.pi
        if wrapped == -math.pi and step > 0.0:
            wrapped = math.pi
        if not abs(step) < math.pi:
            total += wrapped - step
        out[k] = angles[k] + total


def warm_up() -> None:
    """Compile (or load from numba's cache) the checks for the types they are called with."""
    rows, bound = frozen(np.zeros((2, 1))), frozen(np.ones(1))
    first_flip(frozen(np.arange(2.0)), rows, rows, rows, 1e-3, 0.1, 0.005, np.empty(2))
    outside(rows, -bound, bound)
    beyond(rows, bound)
    unwrap(frozen(np.zeros(2)), np.empty(2))
    three = frozen(np.zeros((3, 1)))
    derivative(frozen(np.arange(3.0)), three, np.empty((3, 1)))
