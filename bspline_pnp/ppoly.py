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


r"""Vector-valued piecewise polynomials in the power basis.

On interval :math:`i`, :math:`[\beta_i, \beta_{i+1})`, the curve is

.. math:: \mathbf{p}(\tau) = \sum_{j=0}^{k} \mathbf{c}_{i,j} (\tau - \beta_i)^j .

The quintic B-spline profile and the piecewise 4-5-6-7 baseline are both stored
this way, which makes evaluation a gather plus Horner's rule and lets the peak and
RMS of the norm of any derivative be computed exactly: on each interval
:math:`\|\mathbf{p}^{(r)}\|^2` is a polynomial, its maxima lie at the interval ends
or at real roots of its derivative, and its integral is closed-form.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import functools
import math

import numpy as np


GRID = 256
GRID_CANDIDATES = 4
NEWTON_STEPS = 2


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class PiecewisePolynomial:
    """A curve in R^d, piecewise polynomial of degree k in tau.

    Attributes:
        breaks: Interval ends, strictly increasing, shape (m + 1,).
        coeffs: Power-basis coefficients in the local variable tau - breaks[i],
            lowest power first, shape (m, k + 1, d).
    """

    breaks: np.ndarray = field(hash=False)
    coeffs: np.ndarray = field(hash=False)

    def __hash__(self) -> int:
        """Identity hash, so that per-curve caches work on this immutable object."""
        return id(self)

    def __eq__(self, other) -> bool:
        """Identity: two curves are equal only if they are the same object."""
        return self is other

    @classmethod
    def from_arrays(cls, breaks: np.ndarray, coeffs: np.ndarray) -> 'PiecewisePolynomial':
        """Build from arrays that are already checked (no copies are made)."""
        return cls(_readonly(np.asarray(breaks, dtype=float)),
                   _readonly(np.asarray(coeffs, dtype=float)))

    @property
    def degree(self) -> int:
        """Polynomial degree k of every piece."""
        return self.coeffs.shape[1] - 1

    def derivative_coeffs(self, order: int) -> np.ndarray:
        """Coefficients of the derivative of the given order, shape (m, k + 1 - order, d)."""
        if order == 0:
            return self.coeffs
        k = self.degree
        if order > k:
            return np.zeros((self.coeffs.shape[0], 1, self.coeffs.shape[2]))
        return self.coeffs[:, order:, :] * _falling_factorials(k, order)[None, :, None]

    def evaluate(self, tau: np.ndarray, order: int = 0) -> np.ndarray:
        """Evaluate the derivative of the given order.

        Args:
            tau: Parameter values, any shape, inside [breaks[0], breaks[-1]].
            order: Derivative order (0 for position).

        Returns:
            Values with shape tau.shape + (d,).
        """
        tau = np.asarray(tau, dtype=float)
        flat = tau.reshape(-1)
        index = np.searchsorted(self.breaks, flat, side='right') - 1
        np.clip(index, 0, self.coeffs.shape[0] - 1, out=index)
        x = (flat - self.breaks[index])[:, None]
        c = self.derivative_coeffs(order)[index]
        result = c[:, -1, :].copy()
        for j in range(c.shape[1] - 2, -1, -1):
            result *= x
            result += c[:, j, :]
        return result.reshape(tau.shape + (self.coeffs.shape[2],))

    def sample(self, tau: np.ndarray, max_order: int) -> np.ndarray:
        """Evaluate derivatives 0..max_order at once.

        Args:
            tau: Parameter values inside [breaks[0], breaks[-1]], shape (N,).
            max_order: Highest derivative order wanted.

        Returns:
            Values of shape (N, max_order + 1, d).
        """
        tau = np.asarray(tau, dtype=float)
        m, n, d = self.coeffs.shape
        index = np.searchsorted(self.breaks[1:-1], tau, side='right')
        x = tau - self.breaks[index]
        out = np.einsum('nk,nkc->nc', x[:, None] ** np.arange(n), self._stacked(max_order)[index])
        return out.reshape(tau.size, max_order + 1, d)

    @functools.lru_cache(maxsize=4)
    def _stacked(self, max_order: int) -> np.ndarray:
        """Coefficients of derivatives 0..max_order side by side, shape (m, k + 1, R * d)."""
        m, n, d = self.coeffs.shape
        stacked = np.zeros((m, n, max_order + 1, d))
        for r in range(max_order + 1):
            c = self.derivative_coeffs(r)
            stacked[:, :c.shape[1], r, :] = c
        return stacked.reshape(m, n, -1)

    def norm_peaks(self, orders: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Peaks of ||p^(r)|| for every r in orders, and the tau where each occurs.

        See :meth:`norm_stats`, which also gives the RMS values.
        """
        peaks, where, _ = self.norm_stats(orders)
        return peaks, where

    def norm_stats(self, orders: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Peak, where the peak is, and RMS of ||p^(r)|| for every r in orders.

        The squared norm, a polynomial on each span, is evaluated on a grid of
        GRID points per span; the best GRID_CANDIDATES grid points of each order are
        then polished by Newton's method on the derivative of the squared norm,
        staying within one grid step. A peak at a span end is taken as it is.
        The result is the exact peak up to about 1e-12 relative whenever the local
        maxima of a span are more than one grid step (1/255 of the span) apart, which
        the tests check against the companion-matrix roots in
        :func:`norm_peaks_by_roots`; it is never below the grid maximum.

        The RMS is closed-form (see :meth:`norm_rms`).

        Returns:
            (peaks, where, rms), each of shape (len(orders),).
        """
        widths = np.diff(self.breaks)
        m = widths.size
        squares = [self._norm_squared_scaled(r, widths) for r in orders]
        width = max(q.shape[1] for q in squares)
        q = np.zeros((len(orders), m, width))
        for o, square in enumerate(squares):
            q[o, :, :square.shape[1]] = square
        grid_values = (q @ _grid_powers(width)).reshape(len(orders), -1)
        best = np.argpartition(-grid_values, GRID_CANDIDATES - 1, axis=1)[:, :GRID_CANDIDATES]
        span, node = np.divmod(best, GRID)
        y0 = node / (GRID - 1.0)
        c = q[np.arange(len(orders))[:, None], span]
        powers = np.arange(width)
        d1 = c[..., 1:] * powers[1:]
        d2 = d1[..., 1:] * powers[1:-1]
        y = y0
        step = 1.0 / (GRID - 1.0)
        lo = np.maximum(y0 - step, 0.0)
        hi = np.minimum(y0 + step, 1.0)
        for _ in range(NEWTON_STEPS):
            yp = y[..., None] ** powers
            slope = np.sum(d1 * yp[..., :-1], axis=-1)
            curvature = np.sum(d2 * yp[..., :-2], axis=-1)
            # Newton only where the squared norm is concave; elsewhere stay put.
            y = np.clip(y - slope / np.where(curvature < 0.0, curvature, -np.inf), lo, hi)
        polished = np.sum(c * y[..., None] ** powers, axis=-1)
        grid_best = np.take_along_axis(grid_values, best, axis=1)
        use_polished = polished >= grid_best
        values = np.where(use_polished, polished, grid_best)
        y = np.where(use_polished, y, y0)
        pick = np.argmax(values, axis=1)
        rows = np.arange(len(orders))
        peaks = np.sqrt(np.maximum(values[rows, pick], 0.0))
        chosen = span[rows, pick]
        where = self.breaks[chosen] + widths[chosen] * y[rows, pick]
        integrals = (q @ (1.0 / np.arange(1.0, width + 1.0))) @ widths
        rms = np.sqrt(np.maximum(integrals / (self.breaks[-1] - self.breaks[0]), 0.0))
        return peaks, where, rms

    def norm_rms(self, order: int) -> float:
        """Root mean square of ||p^(order)|| over [breaks[0], breaks[-1]] (closed form)."""
        return float(self.norm_stats((order,))[2][0])

    def _norm_squared_scaled(self, order: int, widths: np.ndarray) -> np.ndarray:
        """Coefficients of ||p^(order)||^2 in y = x / width, shape (m, 2 * (k - order) + 1)."""
        c = self.derivative_coeffs(order)
        n = c.shape[1]
        c = c * (widths[:, None] ** np.arange(n))[:, :, None]
        outer = np.einsum('mad,mbd->mab', c, c).reshape(c.shape[0], n * n)
        return outer @ _antidiagonal_sum(n)


@functools.lru_cache(maxsize=None)
def _antidiagonal_sum(n: int) -> np.ndarray:
    """Matrix S with (outer(a, b).ravel() @ S)[j] = sum over i + l = j of a_i b_l."""
    matrix = np.zeros((n * n, 2 * n - 1))
    i, j = np.divmod(np.arange(n * n), n)
    matrix[np.arange(n * n), i + j] = 1.0
    matrix.setflags(write=False)
    return matrix


@functools.lru_cache(maxsize=None)
def _falling_factorials(k: int, order: int) -> np.ndarray:
    """j! / (j - order)! for j = order..k, the factors of the order-th derivative."""
    factors = np.array([math.perm(j, order) for j in range(order, k + 1)], dtype=float)
    factors.setflags(write=False)
    return factors


@functools.lru_cache(maxsize=None)
def _grid_powers(width: int) -> np.ndarray:
    """Powers y^k of the grid nodes, shape (width, GRID)."""
    nodes = np.linspace(0.0, 1.0, GRID)
    matrix = nodes[None, :] ** np.arange(width)[:, None]
    matrix.setflags(write=False)
    return matrix


def norm_peaks_by_roots(curve: PiecewisePolynomial, order: int) -> float:
    """Peak of ||p^(order)|| from the real roots of d/dy ||p^(order)||^2 on every span.

    Slow and plainly exact (one companion-matrix eigenvalue problem per span): the
    reference against which :meth:`PiecewisePolynomial.norm_peaks` is tested.
    """
    widths = np.diff(curve.breaks)
    q = curve._norm_squared_scaled(order, widths)
    best = 0.0
    for row in q:
        derivative = np.polynomial.polynomial.polyder(row)
        candidates = [0.0, 1.0]
        if np.any(derivative != 0.0):
            roots = np.polynomial.polynomial.polyroots(np.trim_zeros(derivative, 'b'))
            candidates += [r.real for r in roots if abs(r.imag) < 1e-6 and 0.0 < r.real < 1.0]
        best = max(best, float(np.max(np.polynomial.polynomial.polyval(candidates, row))))
    return math.sqrt(best)
