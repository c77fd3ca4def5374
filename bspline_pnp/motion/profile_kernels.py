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


r"""Compiled (numba) kernels of the planner's hot path: spline solve, exact peaks, sampling.

Scalar loops instead of about 150 small NumPy calls (3-5 us each), so that the numerical
part of a plan costs tens of microseconds:

- :func:`spline_coeffs` solves the 36 x 36 span-by-span system of the quintic B-spline
  (see ``bspline_profile``) by LU with partial pivoting, then refines once with the
  residual formed by compensated dot products (error-free TwoSum / TwoProduct), which is
  at least as accurate as the extended-precision residual of the NumPy form;
- :func:`norm_stats` finds the peak of :math:`\|s\odot\mathbf{p}^{(r)}\|` on a grid of
  ``GRID`` points per span, polishes every grid maximum near the best by safeguarded
  Newton on the derivative of the squared norm within one grid step either side, and
  integrates the squared norm in closed form for the RMS;
- :func:`sample` evaluates derivatives of any order by Horner's rule, all orders and axes
  together, and :func:`sample_move` does so for orders 0..3 straight into the base frame
  (Eq. 1) with the yaw along the u profile;
- :func:`timed_move` times and samples the usual plan (unshaped, under Cartesian limits)
  in one call: the peaks, the bound of each limit and T (Eq. 26), the sample times, the
  samples and the via points.

``bspline_pnp.motion.planner.warm_up`` compiles them (or loads them from numba's cache) once,
at installation.
"""

import math

import numba
import numpy as np

DEGREE = 5
SPANS = 6
SIZE = SPANS * (DEGREE + 1)
GRID = 64  # a multiple of 4 (norm_stats keeps four running maxima)
MAX_ITERATIONS = 60  # safeguarded Newton, per bracket
#: Grid values this far (relative) below the best so far are not polished. This assumes
#: the maximum within one grid step of a grid point exceeds it by less, which holds by
#: orders of magnitude for the motion profiles (tests against companion-matrix roots).
SCREEN = 1e-2
_SPLIT = 134217729.0  # 2^27 + 1, Dekker's splitting constant
#: Outcomes of ``timed_move``: done, a given T below the limits' need, too many samples,
#: no motion (left to the general path).
TIMED, SHORT_T, TOO_MANY_SAMPLES, NO_MOTION = 0, 1, 2, 3
#: ``timed_move``'s buffer: per sample t, the position, velocity, acceleration and jerk
#: (4 x 3), the yaw and its derivatives (4) and the phase (4); then the via points (5 x 3),
#: their times (5), the stats (3 x 3) and the bounds (5).
PER_SAMPLE = 21
TAIL = 34


@numba.njit(cache=True, inline='always')
def _two_product(a, b):
    p = a * b
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@numba.njit(cache=True, inline='always')
def _two_sum(a, b):
    s = a + b
    z = s - a
    return s, (a - (s - z)) + (b - z)


@numba.njit(cache=True)
def _falling(n):
    """Table f[r, i] = i! / (i - r)! for i >= r, else 0, shape (n, n)."""
    f = np.zeros((n, n))
    for i in range(n):
        f[0, i] = 1.0
        for r in range(1, i + 1):
            f[r, i] = f[r - 1, i] * (i - r + 1)
    return f


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def _lu(a, pivots, first, last):
    """LU with partial pivoting in place; first[i] / last[i]: nonzero range of row i of L / U."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big, p = abs(a[i, k]), i
        pivots[k] = p
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        if a[k, k] == 0.0:
            return False
        end = n
        while end > k + 1 and a[k, end - 1] == 0.0:
            end -= 1
        inverse = 1.0 / a[k, k]
        for i in range(k + 1, n):
            factor = a[i, k] * inverse
            a[i, k] = factor
            if factor != 0.0:
                for j in range(k + 1, end):
                    a[i, j] -= factor * a[k, j]
    for i in range(n):
        start = 0
        while start < i and a[i, start] == 0.0:
            start += 1
        first[i] = start
        end = n
        while end > i + 1 and a[i, end - 1] == 0.0:
            end -= 1
        last[i] = end
    return True


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def _lu_solve(lu, pivots, first, last, x):
    n, d = x.shape
    for k in range(n):
        p = pivots[k]
        if p != k:
            for c in range(d):
                x[k, c], x[p, c] = x[p, c], x[k, c]
    for c in range(d):
        for i in range(n):
            s = x[i, c]
            for j in range(first[i], i):
                s -= lu[i, j] * x[j, c]
            x[i, c] = s
        for i in range(n - 1, -1, -1):
            s = x[i, c]
            for j in range(i + 1, last[i]):
                s -= lu[i, j] * x[j, c]
            x[i, c] = s / lu[i, i]


@numba.njit(cache=True)
def spline_system(widths):
    """Build the 36 x 36 matrix of the span-by-span system for knot-span widths (6,).

    Unknowns a[j, i], the coefficient of y^i on span j with y = (tau - beta_j) / h_j.
    Rows 0-24: C0..C4 continuity at the five interior knots (scaled by h_j^r); 25-29:
    the via points at the starts of spans 0, 2, 3, 4 and the end of span 5; 30-35: zero
    derivatives of orders 1-3 at both ends.
    """
    n = DEGREE + 1
    f = _falling(n)
    m = np.zeros((SIZE, SIZE))
    row = 0
    for j in range(SPANS - 1):
        ratio = widths[j] / widths[j + 1]
        for r in range(DEGREE):
            for i in range(n):
                m[row, j * n + i] = f[r, i]
            m[row, (j + 1) * n + r] = -(ratio ** r) * f[r, r]
            row += 1
    for j in (0, 2, 3, 4):
        m[row, j * n] = 1.0
        row += 1
    for i in range(n):
        m[row, (SPANS - 1) * n + i] = 1.0
    row += 1
    for r in range(1, 4):
        m[row, r] = 1.0
        for i in range(n):
            m[row + 1, (SPANS - 1) * n + i] = f[r, i]
        row += 2
    return m


@numba.njit(cache=True)
def spline_coeffs(k1, k2, via, breaks, coeffs):
    """Power-basis coefficients of the quintic B-spline profile of Eq. 14's knots.

    Args:
        k1: Time ratio factor in (0, 1), checked by the caller.
        k2: Time ratio factor in (0, 1), checked by the caller.
        via: Via-point values at tau = 0, k1/2, 1/2, 1 - k1/2, 1, shape (5, d).
        breaks: Output, the span ends, shape (7,).
        coeffs: Output, coefficients in x = tau - breaks[j], lowest power first, (6, 6, d).

    Returns:
        False if the system is singular (not for k1, k2 in (0, 1)).
    """
    n = DEGREE + 1
    d = via.shape[1]
    breaks[0] = 0.0
    breaks[1] = 0.5 * k1 * k2
    breaks[2] = 0.5 * k1
    breaks[3] = 0.5
    breaks[4] = 1.0 - 0.5 * k1
    breaks[5] = 1.0 - 0.5 * k1 * k2
    breaks[6] = 1.0
    widths = np.empty(SPANS)
    for j in range(SPANS):
        widths[j] = breaks[j + 1] - breaks[j]
    matrix = spline_system(widths)
    lu = matrix.copy()
    pivots = np.empty(SIZE, dtype=np.int64)
    first = np.empty(SIZE, dtype=np.int64)
    last = np.empty(SIZE, dtype=np.int64)
    if not _lu(lu, pivots, first, last):
        return False
    rhs = np.zeros((SIZE, d))
    for k in range(5):
        for c in range(d):
            rhs[25 + k, c] = via[k, c]
    x = rhs.copy()
    _lu_solve(lu, pivots, first, last, x)
    residual = np.empty((SIZE, d))
    columns = np.empty(DEGREE + 2, dtype=np.int64)
    for i in range(SIZE):
        count = 0
        for j in range(SIZE):
            if matrix[i, j] != 0.0:
                columns[count] = j
                count += 1
        for c in range(d):
            s, e = rhs[i, c], 0.0
            for t in range(count):
                j = columns[t]
                p, q = _two_product(matrix[i, j], -x[j, c])
                s, z = _two_sum(s, p)
                e += z + q
            residual[i, c] = s + e
    _lu_solve(lu, pivots, first, last, residual)
    for j in range(SPANS):
        scale = 1.0
        for i in range(n):
            for c in range(d):
                coeffs[j, i, c] = (x[j * n + i, c] + residual[j * n + i, c]) / scale
            scale *= widths[j]
    return True


@numba.njit(cache=True, error_model='numpy', fastmath={'contract'})
def _horner(q, count, y):
    value = q[count - 1]
    for k in range(count - 2, -1, -1):
        value = value * y + q[k]
    return value


@numba.njit(cache=True, error_model='numpy', fastmath={'contract'})
def _polish(q1, q2, count, y, lo, hi):
    """Find a local maximum near y in [lo, hi] from the slope q1 and curvature q2.

    Where the slope falls from + to - over [lo, hi], safeguarded Newton (bisection for a
    step that leaves the bracket or meets a convex point) converges to the root. Where
    the end slopes do not show it (a maximum next to a near-flat end), plain Newton from
    y while the polynomial is concave. The caller keeps the result only if it is higher.
    """
    f_lo, f_hi = _horner(q1, count - 1, lo), _horner(q1, count - 1, hi)
    bracketed = f_lo > 0.0 and f_hi < 0.0
    z = 0.5 * (lo + hi) if bracketed else y
    for _ in range(MAX_ITERATIONS):
        slope = _horner(q1, count - 1, z)
        if slope == 0.0:
            return z
        curvature = _horner(q2, count - 2, z)
        step = slope / curvature if curvature < 0.0 else 0.0
        candidate = z - step
        if bracketed:
            if slope > 0.0:
                lo = z
            else:
                hi = z
            if not (curvature < 0.0 and lo < candidate < hi):
                candidate = 0.5 * (lo + hi)
        elif curvature >= 0.0:
            return z
        else:
            candidate = min(max(candidate, lo), hi)
        if abs(candidate - z) <= 1e-15 * max(abs(z), 1e-300):
            return candidate
        z = candidate
    return z


@numba.njit(cache=True, error_model='numpy')
def _sign_change(q, count, lo, hi, f_lo):
    """Return the root where the polynomial q (count coefficients) changes sign in [lo, hi].

    f_lo is q(lo), and q(hi) has the other sign; bisection to the last bit.
    """
    for _ in range(200):
        middle = 0.5 * (lo + hi)
        if not lo < middle < hi:
            break
        f = _horner(q, count, middle)
        if f == 0.0:
            return middle
        if (f < 0.0) == (f_lo < 0.0):
            lo, f_lo = middle, f
        else:
            hi = middle
    return 0.5 * (lo + hi)


@numba.njit(cache=True, error_model='numpy')
def channel_range(breaks, coeffs, channel, out):
    """Smallest and largest value of one coordinate over the curve, into out (2,) (exact).

    From the span ends and the sign changes of the coordinate's derivative in each span:
    the roots of each derivative split the span into pieces where the one below it is
    monotonic, so that, from the highest order down, every sign change of each is
    bracketed and found by bisection (a root shared with the order above is kept too).

    Args:
        breaks: Span ends, shape (m + 1,).
        coeffs: Coefficients in x = tau - breaks[j], lowest power first, (m, n, d).
        channel: The coordinate.
        out: Output (low, high).
    """
    m, n, _ = coeffs.shape
    low, high = math.inf, -math.inf
    derivatives = np.zeros((n, n))  # row r: the r-th derivative, n - r coefficients
    roots = np.empty(n + 1)
    found = np.empty(n + 1)
    for j in range(m):
        width = breaks[j + 1] - breaks[j]
        for i in range(n):
            derivatives[0, i] = coeffs[j, i, channel]
        for r in range(1, n):
            for i in range(n - r):
                derivatives[r, i] = derivatives[r - 1, i + 1] * (i + 1)
        count = 0  # the sorted roots in (0, width) of the order above
        for r in range(n - 2, 0, -1):
            row = derivatives[r]
            new = 0
            before, f_before = 0.0, _horner(row, n - r, 0.0)
            for s in range(count + 1):
                x = roots[s] if s < count else width
                f = _horner(row, n - r, x)
                if (f_before < 0.0 < f) or (f < 0.0 < f_before):
                    found[new] = _sign_change(row, n - r, before, x, f_before)
                    new += 1
                elif f == 0.0 and s < count:
                    found[new] = x
                    new += 1
                before, f_before = x, f
            for s in range(new):
                roots[s] = found[s]
            count = new
        for s in range(count + 2):
            x = roots[s] if s < count else (0.0 if s == count else width)
            value = _horner(derivatives[0], n, x)
            low, high = min(low, value), max(high, value)
    out[0], out[1] = low, high


@numba.njit(cache=True, error_model='numpy')
def _stacked_table(coeffs, orders):
    """Tabulate derivatives 0..orders-1 side by side per power, zero-padded, (m, n, R * d).

    With the chains of all orders and axes in the last axis, Horner's rule runs them
    together (one vector operation per power) instead of one latency-bound chain each.
    """
    m, n, d = coeffs.shape
    table = np.zeros((m, n, orders * d))
    for j in range(m):
        for c in range(d):
            for i in range(n):
                table[j, i, c] = coeffs[j, i, c]
            for r in range(1, orders):
                for i in range(n - r):
                    table[j, i, r * d + c] = table[j, i + 1, (r - 1) * d + c] * (i + 1)
    return table


@numba.njit(cache=True, error_model='numpy', fastmath={'contract'})
def norm_stats(breaks, coeffs, scale, orders, peaks, where, rms):
    """Peak, where it is, and RMS of ||scale * p^(r)|| over the curve, for r in orders.

    Args:
        breaks: Span ends, shape (m + 1,).
        coeffs: Coefficients in x = tau - breaks[j], lowest power first, (m, n, d).
        scale: Factor of each axis, shape (d,).
        orders: Derivative orders, shape (k,).
        peaks: Output, shape (k,).
        where: Output, tau of each peak, shape (k,).
        rms: Output, shape (k,).
    """
    m, n, d = coeffs.shape
    top = 0
    for o in range(orders.shape[0]):
        top = max(top, orders[o])
    table = _stacked_table(coeffs, min(top, n - 1) + 1)
    step = 1.0 / (GRID - 1.0)
    nodes = np.empty(GRID)
    for g in range(GRID):
        nodes[g] = g * step
    a = np.empty(n)
    q = np.empty(2 * n)
    q1 = np.empty(2 * n)
    q2 = np.empty(2 * n)
    values = np.empty(GRID)
    for o in range(orders.shape[0]):
        r = orders[o]
        best, best_tau, integral = -1.0, breaks[0], 0.0
        count = n - r
        qcount = 2 * count - 1 if count > 0 else 1
        for j in range(m):
            width = breaks[j + 1] - breaks[j]
            for k in range(qcount):
                q[k] = 0.0
            for c in range(d):
                power = scale[c]
                for i in range(count):
                    a[i] = table[j, i, r * d + c] * power
                    power *= width
                for i in range(count):
                    for k in range(count):
                        q[i + k] += a[i] * a[k]
            area = 0.0
            for k in range(qcount):
                area += q[k] / (k + 1.0)
            integral += area * width
            for k in range(qcount - 1):
                q1[k] = q[k + 1] * (k + 1)
            for k in range(qcount - 2):
                q2[k] = q1[k + 1] * (k + 1)
            for g in range(GRID):
                values[g] = q[qcount - 1]
            for k in range(qcount - 2, -1, -1):
                coefficient = q[k]
                for g in range(GRID):
                    values[g] = values[g] * nodes[g] + coefficient
            m0, m1, m2, m3 = values[0], values[1], values[2], values[3]
            for g in range(4, GRID, 4):  # four running maxima: not one chain of GRID steps
                m0, m1 = max(m0, values[g]), max(m1, values[g + 1])
                m2, m3 = max(m2, values[g + 2]), max(m3, values[g + 3])
            span_max = max(max(m0, m1), max(m2, m3))
            if span_max < best * (1.0 - SCREEN):
                continue
            threshold = max(best, span_max) * (1.0 - SCREEN)
            for g in range(GRID):
                value = values[g]
                if value < threshold:
                    continue
                if (g > 0 and value < values[g - 1]) or (g < GRID - 1 and value < values[g + 1]):
                    continue
                y = nodes[g]
                if qcount > 2:
                    start = y
                    for lo, hi in ((max(start - step, 0.0), start),
                                   (start, min(start + step, 1.0))):
                        if hi <= lo:
                            continue
                        z = _polish(q1, q2, qcount, start, lo, hi)
                        polished = _horner(q, qcount, z)
                        if polished >= value:
                            value, y = polished, z
                if value > best:
                    best, best_tau = value, breaks[j] + width * y
        peaks[o] = math.sqrt(max(best, 0.0))
        where[o] = best_tau
        rms[o] = math.sqrt(max(integral / (breaks[m] - breaks[0]), 0.0))


@numba.njit(cache=True, error_model='numpy')
def _span(breaks, x):
    last = breaks.shape[0] - 2
    j = 0
    while j < last and x >= breaks[j + 1]:
        j += 1
    return j


@numba.njit(cache=True, error_model='numpy', fastmath={'contract'})
def sample(breaks, coeffs, tau, out):
    """Evaluate derivatives 0..R-1 at every tau (any order, in the breaks), out (N, R, d)."""
    m, n, d = coeffs.shape
    orders = out.shape[1]
    width = orders * d
    table = _stacked_table(coeffs, orders)
    values = np.empty(width)
    for k in range(tau.shape[0]):
        j = _span(breaks, tau[k])
        x = tau[k] - breaks[j]
        for w in range(width):
            values[w] = table[j, n - 1, w]
        for i in range(n - 2, -1, -1):
            for w in range(width):
                values[w] = values[w] * x + table[j, i, w]
        for r in range(orders):
            for c in range(d):
                out[k, r, c] = values[r * d + c]


@numba.njit(cache=True, error_model='numpy', fastmath={'contract'})
def sample_move(breaks, coeffs, t, duration, axes, origin, yaw_start, yaw_change, cartesian,
                yaw, phase):
    """Sample a two-axis (s_u, v) profile at times t into the base frame.

    Args:
        breaks: Span ends in tau, shape (7,).
        coeffs: Coefficients of (s_u, v), shape (m, n, 2).
        t: Times [s], shape (N,).
        duration: Cycle time T [s] > 0.
        axes: Base-frame images of the unit s_u and v, shape (2, 3) (Eq. 1, b included).
        origin: Pick point [m], shape (3,).
        yaw_start: Start yaw [rad].
        yaw_change: Yaw change [rad].
        cartesian: Output, position to jerk, shape (4, N, 3).
        yaw: Output, yaw to yaw jerk, shape (4, N).
        phase: Output, s_u and its first three time derivatives, shape (N, 4).
    """
    m, n, _ = coeffs.shape
    table = _stacked_table(coeffs, 4)
    # Scalars rather than a scratch array, so that the Horner chains stay in registers
    # (stores to the outputs could alias a scratch array): about 30 % faster.
    s1 = 1.0 / duration
    s2 = s1 / duration
    s3 = s2 / duration
    a00, a01, a02 = axes[0, 0], axes[0, 1], axes[0, 2]
    a10, a11, a12 = axes[1, 0], axes[1, 1], axes[1, 2]
    for k in range(t.shape[0]):
        tau = min(max(t[k] / duration, 0.0), 1.0)
        j = _span(breaks, tau)
        x = tau - breaks[j]
        row = table[j, n - 1]
        u0, v0, u1, v1, u2, v2, u3, v3 = (row[0], row[1], row[2], row[3], row[4], row[5],
                                          row[6], row[7])
        for i in range(n - 2, -1, -1):
            row = table[j, i]
            u0, v0 = u0 * x + row[0], v0 * x + row[1]
            u1, v1 = u1 * x + row[2], v1 * x + row[3]
            u2, v2 = u2 * x + row[4], v2 * x + row[5]
            u3, v3 = u3 * x + row[6], v3 * x + row[7]
        u1, v1, u2, v2, u3, v3 = u1 * s1, v1 * s1, u2 * s2, v2 * s2, u3 * s3, v3 * s3
        for r, u, v in ((0, u0, v0), (1, u1, v1), (2, u2, v2), (3, u3, v3)):
            cartesian[r, k, 0] = u * a00 + v * a10
            cartesian[r, k, 1] = u * a01 + v * a11
            cartesian[r, k, 2] = u * a02 + v * a12
            yaw[r, k] = yaw_change * u
            phase[k, r] = u
        for c in range(3):
            cartesian[0, k, c] += origin[c]
        yaw[0, k] = yaw_change * u0 + yaw_start


@numba.njit(cache=True, inline='always')
def _unsampled(status, value, binding):
    """Return an outcome of ``timed_move`` without samples (an empty buffer)."""
    return status, value, binding, np.empty(0)


@numba.njit(cache=True, error_model='numpy')
def timed_move(breaks, coeffs, b, gamma, origin, u_via, v_via, via_tau, limits, given, period,
               max_samples, yaw_start, yaw_change, margin):
    """Time and sample an unshaped two-axis move in one call (``planner.plan``'s usual case).

    The peaks and RMS of the path derivatives (:func:`norm_stats`, scale (b, 1)), each
    limit's bound on T and the binding one (``timing.cycle_time``, same arithmetic), the
    sample times (``planner.sample_times``), the samples (:func:`sample_move`), and the via
    points and times.

    Args:
        breaks, coeffs: The (s_u, v) curve.
        b, gamma, origin, u_via, v_via: The local frame: width, heading, pick point (3,) and
            the normalized u and the v coordinates of the via points (5,) each.
        via_tau: Normalized via times (5,).
        limits: [v], [a], [j], [yaw rate], [yaw acceleration] (5,); nan where not given.
        given: T to use [s], or nan for the limits' shortest.
        period: Sample period [s].
        max_samples: Most samples allowed.
        yaw_start, yaw_change: [rad].
        margin: Relative stretch of T over its binding bound.

    Returns:
        (status, T, binding, buffer): status TIMED, or SHORT_T for a given T below the
        limits' need (T is then that need), TOO_MANY_SAMPLES (T is the count), NO_MOTION
        (the caller takes the general path); binding is the index of the bound that set
        T, or -1 for a given T. The buffer ((PER_SAMPLE N + TAIL,), empty unless TIMED)
        holds, each contiguous: the times t (N,), position, velocity, acceleration and
        jerk (4, N, 3), yaw and its derivatives (4, N), the phase (N, 4), the via points
        P1..P5 (5, 3) [m] and their times (5,) [s], the peaks, where and RMS of orders 1,
        2, 3 (3, 3) (normalized time) and each limit's bound on T (5,) [s], nan where not
        given. One array, so that one object crosses into Python.
    """
    stats, bounds = np.empty((3, 3)), np.empty(5)
    orders = np.arange(1, 4)
    norm_stats(breaks, coeffs, np.array([b, 1.0]), orders, stats[0], stats[1], stats[2])
    yaw_peaks = np.zeros(2)
    if yaw_change != 0.0 and (not math.isnan(limits[3]) or not math.isnan(limits[4])):
        spare = np.empty((2, 2))
        norm_stats(breaks, coeffs, np.array([1.0, 0.0]), orders[:2], yaw_peaks, spare[0],
                   spare[1])
        for r in range(2):
            yaw_peaks[r] = abs(yaw_change) * yaw_peaks[r]
    bounds[:] = np.nan
    bounds[0] = stats[0, 0] / limits[0]
    bounds[1] = math.sqrt(stats[0, 1] / limits[1])
    if not math.isnan(limits[2]):
        bounds[2] = (stats[0, 2] / limits[2]) ** (1.0 / 3.0)
    if not math.isnan(limits[3]):
        bounds[3] = yaw_peaks[0] / limits[3]
    if not math.isnan(limits[4]):
        bounds[4] = math.sqrt(yaw_peaks[1] / limits[4])
    binding = 0
    for i in range(1, 5):
        if bounds[i] > bounds[binding]:  # nan never wins; the first of equal ones does
            binding = i
    if not bounds[binding] > 0.0:
        return _unsampled(NO_MOTION, 0.0, binding)
    duration = bounds[binding] * (1.0 + margin)
    if not math.isnan(given):
        if given < duration / (1.0 + 1e-9):
            return _unsampled(SHORT_T, duration, binding)
        duration, binding = given, -1
    count = int(math.floor(duration / period + 1e-9)) + 1
    if count + 1 > max_samples:
        return _unsampled(TOO_MANY_SAMPLES, float(count + 1), binding)
    extra = 1 if duration - (count - 1) * period > 1e-9 * max(period, duration) else 0
    size = count + extra
    buffer = np.empty(PER_SAMPLE * size + TAIL)
    t = buffer[:size]
    cartesian = buffer[size:13 * size].reshape((4, size, 3))
    yaw = buffer[13 * size:17 * size].reshape((4, size))
    phase = buffer[17 * size:21 * size].reshape((size, 4))
    tail = PER_SAMPLE * size
    via_points = buffer[tail:tail + 15].reshape((5, 3))
    via_times = buffer[tail + 15:tail + 20]
    for k in range(size):
        t[k] = float(k) * period
    t[-1] = duration
    cosine, sine = math.cos(gamma), math.sin(gamma)
    axes = np.zeros((2, 3))
    axes[0, 0], axes[0, 1], axes[0, 2] = b * cosine, b * sine, b * 0.0
    axes[1, 2] = 1.0
    sample_move(breaks, coeffs, t, duration, axes, origin, yaw_start, yaw_change, cartesian,
                yaw, phase)
    bx, by = b * cosine, b * sine
    for i in range(5):
        via_points[i, 0] = origin[0] + bx * u_via[i]
        via_points[i, 1] = origin[1] + by * u_via[i]
        via_points[i, 2] = origin[2] + v_via[i]
        via_times[i] = via_tau[i] * duration
    for i in range(3):
        for c in range(3):
            buffer[tail + 20 + 3 * i + c] = stats[i, c]
    for i in range(5):
        buffer[tail + 29 + i] = bounds[i]
    return TIMED, duration, binding, buffer


@numba.njit(cache=True, error_model='numpy')
def shape_pieces(old, coeffs, new, amplitudes, shifts, scale, axis, out):
    """Add one shaper's delayed copies of coordinate ``axis`` to the shaped pieces ``out``.

    ``old`` (m + 1,) and ``coeffs`` (m, k + 1, d) are the unshaped motion over [0, 1];
    each copy with amplitude ``amplitudes[i]`` runs over [shifts[i], shifts[i] + scale]
    of the new normalized time, holding its first value before and its last after;
    ``new`` (M + 1,) holds every break of every copy, and ``out`` (M, k + 1, d) the local
    power coefficients of p(offset + x / scale) (a Taylor shift, then the scaling).
    """
    m = coeffs.shape[0]
    degree = coeffs.shape[1] - 1
    first = coeffs[0, 0, axis]
    last = 0.0
    width = old[m] - old[m - 1]
    for j in range(degree, -1, -1):
        last = last * width + coeffs[m - 1, j, axis]
    gain = 1.0 / scale
    shifted = np.empty(degree + 1)
    for i in range(amplitudes.shape[0]):
        amplitude, shift = amplitudes[i], shifts[i]
        for piece in range(new.shape[0] - 1):
            middle = 0.5 * (new[piece] + new[piece + 1])
            local = (middle - shift) / scale
            if local <= 0.0:
                out[piece, 0, axis] += amplitude * first
                continue
            if local >= 1.0:
                out[piece, 0, axis] += amplitude * last
                continue
            span = _span(old, local)
            offset = (new[piece] - shift) / scale - old[span]
            # p(offset + g x): Taylor shift by offset (synthetic division), then scale by g
            for k in range(degree + 1):
                shifted[k] = coeffs[span, k, axis]
            for i in range(degree):
                for k in range(degree - 1, i - 1, -1):
                    shifted[k] += offset * shifted[k + 1]
            power = amplitude
            for j in range(degree + 1):
                out[piece, j, axis] += shifted[j] * power
                power *= gain


@numba.njit(cache=True, error_model='numpy')
def shape_columns(old, coeffs, amplitudes, shifts, counts, scale):
    """Convolve every coordinate of a motion with its shaper: (breaks, coefficients).

    ``old`` (m + 1,) and ``coeffs`` (m, k + 1, d) are the unshaped motion over [0, 1];
    coordinate ``axis`` has ``counts[axis]`` impulses, ``amplitudes[axis, i]`` at the
    normalized times ``shifts[axis, i]``, each copy lasting ``scale``. The breaks are
    every copy's breaks and 0 and 1, sorted, repeated ones dropped, inside [0, 1].
    """
    m1 = old.shape[0]
    d = coeffs.shape[2]
    total = 2
    for axis in range(d):
        total += counts[axis] * m1
    candidates = np.empty(total)
    candidates[0] = 0.0
    candidates[1] = 1.0
    n = 2
    for axis in range(d):
        for i in range(counts[axis]):
            for b in range(m1):
                candidates[n] = old[b] * scale + shifts[axis, i]
                n += 1
    candidates.sort()
    breaks = np.empty(total)
    count = 0
    for x in candidates:
        if x < 0.0 or x > 1.0 or (count > 0 and x == breaks[count - 1]):
            continue
        breaks[count] = x
        count += 1
    breaks = breaks[:count].copy()
    out = np.zeros((count - 1, coeffs.shape[1], d))
    for axis in range(d):
        shape_pieces(old, coeffs, breaks, amplitudes[axis, :counts[axis]],
                     shifts[axis, :counts[axis]], scale, axis, out)
    return breaks, out


@numba.njit(cache=True, error_model='numpy')
def lift_column(breaks, coeffs, middle, clearance, column, unit):
    """Add x times column ``unit`` to column ``column`` so that it equals ``clearance``.

    At the normalized time ``middle``; x (returned) is 0 if the unit column is not
    positive there. ``coeffs`` (m, k + 1, d) is changed in place.
    """
    j = _span(breaks, middle)
    x = middle - breaks[j]
    value, response = 0.0, 0.0
    for i in range(coeffs.shape[1] - 1, -1, -1):
        value = value * x + coeffs[j, i, column]
        response = response * x + coeffs[j, i, unit]
    lift = (clearance - value) / response if response > 0.0 else 0.0
    for piece in range(coeffs.shape[0]):
        for i in range(coeffs.shape[1]):
            coeffs[piece, i, column] += lift * coeffs[piece, i, unit]
    return lift
