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


r"""Quintic B-spline motion profile along one or more axes (the paper, Eqs. 3-16).

The profile :math:`s(\tau) = \sum_{i=1}^{11} Q_i N_{i,5}(\tau)`, :math:`0 \le \tau \le 1`,
lives on the knot sequence of Eq. 14,

.. math:: \{0^6,\ k_1 k_2/2,\ k_1/2,\ 1/2,\ 1 - k_1/2,\ 1 - k_1 k_2/2,\ 1^6\},

whose two outer interior knots are the virtual knots. The 11 control points follow
from Eq. 10: the five via-point conditions of Eq. 8 (at 0, k1/2, 1/2, 1 - k1/2, 1)
and the six zero end conditions of Eq. 9 on velocity, acceleration and jerk. Being
quintic, the profile is C4 across every knot.

``control_points`` solves Eq. 10 as written: the basis is built on each of the six knot
spans in the power basis, by the Cox-de Boor recursion of Eq. 4 applied to polynomial
coefficients. The planner's hot path solves for the same spline (quintics joined C4 at
five simple knots) span by span in a compiled kernel (``profile_kernels.spline_coeffs``)
and holds it as a :class:`~bspline_pnp.motion.ppoly.PiecewisePolynomial`.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools

from bspline_pnp.common.errors import InvalidRequestError, require_open_unit
from bspline_pnp.motion import profile_kernels as kernels
from bspline_pnp.motion.indices import PolynomialMotion
from bspline_pnp.motion.ppoly import PiecewisePolynomial, readonly
import numpy as np

DEGREE = 5
N_VIA = 5
N_CONTROL = DEGREE + N_VIA + 1  # n = p + f + 1 = 11
N_KNOTS = N_CONTROL + DEGREE + 1  # m = 17


def knot_vector(k1: float, k2: float) -> np.ndarray:
    """Knot sequence of Eq. 14 for the time-ratio factors k1, k2, shape (17,)."""
    inner = [0.5 * k1 * k2, 0.5 * k1, 0.5, 1.0 - 0.5 * k1, 1.0 - 0.5 * k1 * k2]
    return np.concatenate([np.zeros(DEGREE + 1), inner, np.ones(DEGREE + 1)])


def basis_power_coeffs(knots: np.ndarray) -> np.ndarray:
    r"""Power-basis coefficients of every basis function N_{i,5} on every knot span.

    Args:
        knots: Clamped knot vector with distinct interior knots, shape (17,).

    Returns:
        Array of shape (11, 6, 6): ``out[i, j, :]`` are the coefficients, lowest
        power first, of :math:`N_{i,5}` on span j in the variable
        :math:`x = \tau - \tau_{5 + j}` (0-based knot index).
    """
    spans = np.arange(DEGREE, N_CONTROL)  # spans [t[5], t[6]), ..., [t[10], t[11])
    left = knots[spans]
    n_spans = spans.size
    # Degree 0: N_{i,0} = 1 on span i only.
    basis = np.zeros((N_KNOTS - 1, n_spans, DEGREE + 1))
    basis[spans, np.arange(n_spans), 0] = 1.0
    for p in range(1, DEGREE + 1):
        count = N_KNOTS - 1 - p
        i = np.arange(count)
        d1 = knots[i + p] - knots[i]
        d2 = knots[i + p + 1] - knots[i + 1]
        w1 = np.divide(1.0, d1, out=np.zeros_like(d1), where=d1 > 0)
        w2 = np.divide(1.0, d2, out=np.zeros_like(d2), where=d2 > 0)
        lower = basis[:count]
        upper = basis[1:count + 1]
        # (x + left - t_i) * w1 * N_{i,p-1} + (t_{i+p+1} - left - x) * w2 * N_{i+1,p-1}
        a = (left[None, :] - knots[i][:, None]) * w1[:, None]
        c = (knots[i + p + 1][:, None] - left[None, :]) * w2[:, None]
        new = a[:, :, None] * lower + c[:, :, None] * upper
        new[:, :, 1:] += (w1[:, None, None] * lower[:, :, :-1]
                          - w2[:, None, None] * upper[:, :, :-1])
        basis = new
    return basis


def collocation_matrix(knots: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Matrix A of Eq. 10 (five via-point rows, then six end-condition rows), shape (11, 11)."""
    widths = np.diff(knots[DEGREE:N_CONTROL + 1])
    a = np.empty((N_CONTROL, N_CONTROL))
    a[0] = basis[:, 0, 0]  # s(0)
    a[1] = basis[:, 2, 0]  # s(k1 / 2)
    a[2] = basis[:, 3, 0]  # s(1 / 2)
    a[3] = basis[:, 4, 0]  # s(1 - k1 / 2)
    last = basis[:, -1, :]
    x = widths[-1] ** np.arange(DEGREE + 1)
    a[4] = last @ x  # s(1)
    powers = np.arange(DEGREE + 1)
    for r in (1, 2, 3):
        a[4 + r] = basis[:, 0, r] * float(np.prod(np.arange(1, r + 1)))  # s^(r)(0)
        falling = np.ones(DEGREE + 1)
        for q in range(r):
            falling = falling * (powers - q)
        xr = np.where(powers >= r, widths[-1] ** np.maximum(powers - r, 0), 0.0)
        a[7 + r] = last @ (falling * xr)  # s^(r)(1)
    return a


@dataclass(frozen=True)
class BSplineProfile(PolynomialMotion):
    r"""The quintic B-spline profile of Eq. 3 for several axes sharing one knot vector.

    Attributes:
        k1: Time ratio factor k1 = tau_8 / tau_9 of Eq. 13, in (0, 1).
        k2: Time ratio factor k2 = tau_7 / tau_8 of Eq. 13, in (0, 1).
        via: Via-point values at tau = 0, k1/2, 1/2, 1 - k1/2, 1, shape (5, d).
        curve: The curve in the power basis on the six knot spans.
    """

    k1: float
    k2: float
    via: np.ndarray
    curve: PiecewisePolynomial
    name = 'bspline'
    max_order = DEGREE

    @classmethod
    def create(cls, k1: float, k2: float, via: np.ndarray) -> 'BSplineProfile':
        """Validate the inputs and solve Eq. 10 for the control points.

        Args:
            k1: Time ratio factor in (0, 1).
            k2: Time ratio factor in (0, 1).
            via: Via-point values, one column per axis, shape (5,) or (5, d).

        Raises:
            InvalidRequestError: k1 or k2 outside (0, 1), or a via value not finite.
        """
        k1 = require_open_unit('k1', k1)
        k2 = require_open_unit('k2', k2)
        via = np.array(via, dtype=float)
        if via.ndim == 1:
            via = via[:, None]
        if via.ndim != 2 or via.shape[0] != N_VIA:
            raise InvalidRequestError('via.shape', via.shape, f'({N_VIA},) or ({N_VIA}, d)')
        if not np.all(np.isfinite(via)):
            bad = via[~np.isfinite(via)][0]
            raise InvalidRequestError('via point', float(bad), 'finite real numbers')
        return cls._build(k1, k2, via)

    @classmethod
    def _build(cls, k1: float, k2: float, via: np.ndarray) -> 'BSplineProfile':
        """Fast constructor for callers that have validated k1, k2 and via (5, d)."""
        via = np.ascontiguousarray(via, dtype=float)
        breaks = np.empty(N_CONTROL - DEGREE + 1)
        coeffs = np.empty((N_CONTROL - DEGREE, DEGREE + 1, via.shape[1]))
        if not kernels.spline_coeffs(k1, k2, via, breaks, coeffs):
            raise InvalidRequestError('(k1, k2)', (k1, k2), '(0, 1) x (0, 1)',
                                      'the spline system is singular')
        return cls(k1, k2, readonly(via), PiecewisePolynomial.from_arrays(breaks, coeffs))

    @functools.cached_property
    def knots(self) -> np.ndarray:
        """Knot vector of Eq. 14, shape (17,)."""
        return readonly(knot_vector(self.k1, self.k2))

    @functools.cached_property
    def control_points(self) -> np.ndarray:
        """Control points Q_1..Q_11 of Eq. 10, shape (11, d), solved from A q = b."""
        basis = basis_power_coeffs(self.knots)
        rhs = np.zeros((N_CONTROL, self.via.shape[1]))
        rhs[:N_VIA] = self.via
        return readonly(_refined_solve(collocation_matrix(self.knots, basis), rhs))

    @functools.cached_property
    def via_times(self) -> np.ndarray:
        """Normalized times of the five via points, shape (5,) (read-only, made once)."""
        return readonly(np.array([0.0, 0.5 * self.k1, 0.5, 1.0 - 0.5 * self.k1, 1.0]))

    def evaluate(self, tau: np.ndarray, order: int = 0) -> np.ndarray:
        """Evaluate the derivative of the given order (0 to 5), shape tau.shape + (d,)."""
        return self.curve.evaluate(tau, order)


def _refined_solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve matrix @ x = rhs with one step of iterative refinement.

    The residual is formed in extended precision: both systems are ill-conditioned
    when adjacent knot spans differ greatly in width (k1 or k2 near 0 or 1), and the
    refinement brings the solution back to about the accuracy of the data.
    """
    solution = np.linalg.solve(matrix, rhs)
    residual = rhs.astype(np.longdouble) - matrix.astype(np.longdouble) @ solution
    return solution + np.linalg.solve(matrix, residual.astype(float))
