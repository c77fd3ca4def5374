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
from typing import Optional, Sequence

from bspline_pnp.motion import profile_kernels as kernels
import numpy as np


def readonly(array: np.ndarray) -> np.ndarray:
    """Mark an array read-only in place and return it (results of the core are immutable)."""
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
        return cls(readonly(np.asarray(breaks, dtype=float)),
                   readonly(np.asarray(coeffs, dtype=float)))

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

    def channel_range(self, channel: int) -> tuple[float, float]:
        """Smallest and largest value of one coordinate over the whole curve (exact).

        From the span ends and the real roots of the coordinate's derivative in each span
        (``profile_kernels.channel_range``).
        """
        out = np.empty(2)
        kernels.channel_range(self.breaks, self.coeffs, int(channel), out)
        return float(out[0]), float(out[1])

    def sample(self, tau: np.ndarray, max_order: int) -> np.ndarray:
        """Evaluate derivatives 0..max_order at once.

        Args:
            tau: Parameter values inside [breaks[0], breaks[-1]], shape (N,).
            max_order: Highest derivative order wanted.

        Returns:
            Values of shape (N, max_order + 1, d).
        """
        tau = np.ascontiguousarray(tau, dtype=float).reshape(-1)
        out = np.empty((tau.size, max_order + 1, self.coeffs.shape[2]))
        kernels.sample(self.breaks, self.coeffs, tau, out)
        return out

    def norm_peaks(self, orders: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Peaks of ||p^(r)|| for every r in orders, and the tau where each occurs.

        See :meth:`norm_stats`, which also gives the RMS values.
        """
        peaks, where, _ = self.norm_stats(orders)
        return peaks, where

    def norm_stats(self, orders: tuple[int, ...], scale: Optional[Sequence[float]] = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Peak, where the peak is, and RMS of ||scale * p^(r)|| for every r in orders.

        The squared norm, a polynomial on each span, is evaluated on a grid of
        ``profile_kernels.GRID`` points per span; every grid maximum near the best is then
        polished by safeguarded Newton on the derivative of the squared norm, within one
        grid step either side. The result is the exact peak up to about 1e-12 relative
        whenever the local maxima of a span are more than one grid step (1/63 of the
        span) apart, which the tests check against the companion-matrix roots in
        :func:`norm_peaks_by_roots`; it is never below the grid maximum. The RMS is
        closed-form. Compiled: see ``profile_kernels.norm_stats``.

        Args:
            orders: Derivative orders.
            scale: Factor of each axis (default 1).

        Returns:
            (peaks, where, rms), each of shape (len(orders),).
        """
        d = self.coeffs.shape[2]
        factors = np.ones(d) if scale is None else np.asarray(scale, dtype=float)
        if factors.shape != (d,):
            raise ValueError(f'scale needs {d} values, got {factors.shape}')
        peaks, where, rms = np.empty(len(orders)), np.empty(len(orders)), np.empty(len(orders))
        kernels.norm_stats(self.breaks, self.coeffs, factors, _orders(orders), peaks, where,
                           rms)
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
def _orders(orders: tuple[int, ...]) -> np.ndarray:
    """Return the orders as a read-only int64 array, made once per tuple."""
    array = np.array(orders, dtype=np.int64)
    array.setflags(write=False)
    return array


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
