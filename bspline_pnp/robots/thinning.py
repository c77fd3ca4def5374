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

"""Fewer trajectory points: the samples a quintic between points reproduces.

ros2_control's joint_trajectory_controller (``interpolation_method: splines``) joins two
points that carry positions, velocities and accelerations by the quintic polynomial that
matches all six values, per joint (``Trajectory::interpolate_between_points``); the
simulator does the same. ``thin`` keeps the first and the last sample and, from the start,
each time the farthest later sample such that the quintic from the kept one reproduces the
position of every sample in between within a tolerance, on every joint.
"""

from __future__ import annotations

import numba
import numpy as np


def quintic(t: np.ndarray, t0: np.ndarray, t1: np.ndarray, q0, v0, a0, q1, v1, a1):
    """Quintic interpolation with its first two derivatives at times t (shapes (K, n)).

    Each row k joins (q0, v0, a0)[k] at t0[k] to (q1, v1, a1)[k] at t1[k].
    """
    h = (t1 - t0)[:, None]
    s = ((t - t0)[:, None]) / h
    d = q1 - q0
    # Coefficients of q(s) = sum c_i s^i with the end values and scaled derivatives.
    c0, c1, c2 = q0, v0 * h, 0.5 * a0 * h * h
    c3 = 10 * d - 6 * v0 * h - 4 * v1 * h - 1.5 * a0 * h * h + 0.5 * a1 * h * h
    c4 = -15 * d + 8 * v0 * h + 7 * v1 * h + 1.5 * a0 * h * h - a1 * h * h
    c5 = 6 * d - 3 * v0 * h - 3 * v1 * h - 0.5 * a0 * h * h + 0.5 * a1 * h * h
    q = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    dq = (c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
    ddq = (2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / (h * h)
    return q, dq, ddq


@numba.njit(cache=True, error_model='numpy')
def _fits(t, q, qd, qdd, i, j, tolerance):
    """Whether the quintic from sample i to sample j passes every sample between them."""
    h = t[j] - t[i]
    for joint in range(q.shape[1]):
        q0, v0, a0 = q[i, joint], qd[i, joint] * h, 0.5 * qdd[i, joint] * h * h
        v1, a1 = qd[j, joint] * h, 0.5 * qdd[j, joint] * h * h
        d = q[j, joint] - q0
        c3 = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 3.0 * a0 + a1
        c4 = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 3.0 * a0 - 2.0 * a1
        c5 = 6.0 * d - 3.0 * v0 - 3.0 * v1 - a0 + a1
        for k in range(i + 1, j):
            x = (t[k] - t[i]) / h
            value = q0 + x * (v0 + x * (a0 + x * (c3 + x * (c4 + x * c5))))
            if abs(value - q[k, joint]) > tolerance:
                return False
    return True


@numba.njit(cache=True, error_model='numpy')
def _thin(t, q, qd, qdd, tolerance, kept):
    count = t.shape[0]
    kept[0] = 0
    size = 1
    i = 0
    while i < count - 1:
        # The farthest j with a fit: double the reach while it fits, then bisect.
        good, step = i + 1, 1
        while good + step <= count - 1 and _fits(t, q, qd, qdd, i, good + step, tolerance):
            good += step
            step *= 2
        bad = min(good + step, count)  # first index known not to fit (or past the end)
        while bad - good > 1:
            middle = (good + bad) // 2
            if _fits(t, q, qd, qdd, i, middle, tolerance):
                good = middle
            else:
                bad = middle
        kept[size] = good
        size += 1
        i = good
    return size


def thin(t: np.ndarray, position: np.ndarray, velocity: np.ndarray,
         acceleration: np.ndarray, tolerance: float) -> np.ndarray:
    """Choose the samples to send: the first, the last and as few between as needed.

    Args:
        t: Sample times (N,) [s], increasing.
        position, velocity, acceleration: Joint samples (N, n).
        tolerance: Largest joint position error [rad or m] of the quintic between kept
            samples at any sample left out; 0 keeps every sample.

    Returns:
        Increasing indices (M,), M <= N, starting with 0 and ending with N - 1.
    """
    t = np.ascontiguousarray(t, dtype=float)
    count = len(t)
    if tolerance <= 0.0 or count <= 2:
        return np.arange(count)
    arrays = (np.ascontiguousarray(a, dtype=float) for a in (position, velocity, acceleration))
    kept = np.empty(count, dtype=np.int64)
    size = _thin(t, *arrays, float(tolerance), kept)
    return kept[:size].copy()


def warm_up() -> None:
    """Compile (or load from numba's cache) the thinning kernel for float64 samples."""
    t = np.linspace(0.0, 1.0, 4)
    q = np.outer(t ** 3, [1.0, 2.0])
    thin(t, q, 3 * np.outer(t ** 2, [1.0, 2.0]), 6 * np.outer(t, [1.0, 2.0]), 1e-3)
