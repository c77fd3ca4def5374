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


r"""The paper's two comparison trajectories (Section 3.2), behind the profile interface.

``PiecewisePolyProfile`` ("Piecewise poly"): 4-5-6-7 polynomial laws on each axis, with
tau_v / tau_u = 0.35 and 2 (tau_v + tau_u) = 1 (the paper: tau_v is the time from P1 to
P2, tau_u from P2 to P3). v rises from 0 to v3 over [0, 2 tau_v], so that it passes P2
(half way up, v3 / 2, which is eta h for eta = 1/2) at tau_v, when u starts; it holds v3
and sets down symmetrically over [1 - 2 tau_v, 1]; u goes from 0 to 1 over
[tau_v, 1 - tau_v]. This reading reproduces the paper's Table 1 (normalized a_max 13.69,
j_max 132.48 on the EAC); the other one, v rising over [0, 1/2], gives j_max 129.2 and
leaves the tool 2 mm high when u starts.

``LameProfile`` ("Lame curve"): the upper half of the Lame curve
:math:`|2u/b - 1|^n + |v/h|^n = 1` (n = 3) from P1 over P3 to P5, with a 4-5-6-7 law
along its arc length. Its curvature and the derivative of the curvature along the
arc come from the implicit equation, so velocity, acceleration and jerk are exact
expressions of the arc-length law; the arc length itself is integrated by
Gauss-Legendre quadrature (relative error below 1e-12). Its indices are found
on a dense grid and refined by bounded scalar search (relative accuracy about 1e-9).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Union

from bspline_pnp.common.errors import InvalidRequestError, require_open_unit, require_positive
from bspline_pnp.motion.indices import PolynomialMotion
from bspline_pnp.motion.ppoly import PiecewisePolynomial, readonly
import numpy as np
from numpy.polynomial import polynomial as npoly
from scipy.optimize import brentq, minimize_scalar


#: The 4-5-6-7 law 35 x^4 - 84 x^5 + 70 x^6 - 20 x^7, lowest power first.
LAW_4567 = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])
LAW_4567.setflags(write=False)

PAPER_TAU_RATIO = 0.35
LAME_EXPONENT = 3.0


def _law_piece(law: Union[tuple, float], start: float) -> np.ndarray:
    """Local coefficients (8,) in x = tau - start of a 4-5-6-7 law, or of a constant.

    ``law`` is (t0, t1, a0, a1): a0 + (a1 - a0) L((tau - t0) / (t1 - t0)), composed
    directly in the local variable (no expansion about tau = 0, whose cancellation would
    cost digits); a float is a constant piece.
    """
    out = np.zeros(8)
    if not isinstance(law, tuple):
        out[0] = float(law)
        return out
    t0, t1, a0, a1 = law
    inner = np.array([(start - t0) / (t1 - t0), 1.0 / (t1 - t0)])
    result = np.zeros(1)
    for coefficient in LAW_4567[::-1]:
        result = npoly.polyadd(npoly.polymul(result, inner), [coefficient])
    result = result * (a1 - a0)
    result[0] += a0
    out[:len(result)] = result
    return out


@dataclass(frozen=True)
class PiecewisePolyProfile(PolynomialMotion):
    """The paper's "Piecewise poly" comparison profile.

    Attributes:
        tau_ratio: tau_v / tau_u, the paper's optimized 0.35 by default.
        via: v coordinates of P1..P5 [m] (P2 and P4 give only v3 and dz here).
        curve: Columns s_u and v [m] as a piecewise polynomial of degree 7.
    """

    tau_ratio: float
    v_via: np.ndarray
    curve: PiecewisePolynomial
    name = 'piecewise'
    max_order = 7

    @classmethod
    def create(cls, v_via: np.ndarray, tau_ratio: float = PAPER_TAU_RATIO
               ) -> 'PiecewisePolyProfile':
        """Build the profile for the v via values of a path (see path.LocalFrame)."""
        tau_ratio = require_positive('tau_ratio', tau_ratio)
        if tau_ratio > 1.0:  # the rise over [0, 2 tau_v] must end by the middle
            raise InvalidRequestError('tau_ratio', tau_ratio, '(0, 1]')
        tau_u = 0.5 / (1.0 + tau_ratio)
        tau_v = tau_ratio * tau_u
        v3, dz = float(v_via[2]), float(v_via[4])
        breaks = np.unique([0.0, tau_v, 2.0 * tau_v, 1.0 - 2.0 * tau_v, 1.0 - tau_v, 1.0])
        u_move = (tau_v, 1.0 - tau_v, 0.0, 1.0)
        rise, fall = (0.0, 2.0 * tau_v, 0.0, v3), (1.0 - 2.0 * tau_v, 1.0, v3, dz)
        count = len(breaks) - 1
        coeffs = np.zeros((count, 8, 2))
        for i in range(count):
            middle = 0.5 * (breaks[i] + breaks[i + 1])
            u = 0.0 if middle < tau_v else 1.0 if middle > 1.0 - tau_v else u_move
            v = rise if middle < 2.0 * tau_v else fall if middle > 1.0 - 2.0 * tau_v else v3
            coeffs[i, :, 0] = _law_piece(u, breaks[i])
            coeffs[i, :, 1] = _law_piece(v, breaks[i])
        return cls(tau_ratio, readonly(np.array(v_via, dtype=float)),
                   PiecewisePolynomial.from_arrays(breaks, coeffs))

    @property
    def via_times(self) -> np.ndarray:
        """Times of P1, lift-off (u starts), P3, set-down (u stops), P5."""
        tau_v = self.tau_ratio * 0.5 / (1.0 + self.tau_ratio)
        return np.array([0.0, tau_v, 0.5, 1.0 - tau_v, 1.0])


@dataclass(frozen=True)
class LameProfile:
    """The paper's "Lame curve" comparison profile on a path of width b and height h.

    Attributes:
        b: Path width [m].
        h: Path height [m].
        eta: Lift-off ratio, used only to place P2 and P4 on the curve.
        exponent: Lame exponent n.
        length: Arc length of the path [m].
    """

    b: float
    h: float
    eta: float
    exponent: float
    length: float
    name = 'lame'
    max_order = 3

    @classmethod
    def create(cls, b: float, h: float, eta: float, exponent: float = LAME_EXPONENT
               ) -> 'LameProfile':
        """Build the profile; the path must have equal pick and place heights."""
        b = require_positive('b (Lame curve width)', b)
        h = require_positive('h (Lame curve height)', h)
        eta = require_open_unit('eta', eta)
        exponent = float(exponent)
        if not exponent > 2.0:
            raise InvalidRequestError('Lame exponent', exponent, '(2, inf)')
        table = _arc_table(b, h, exponent)
        return cls(b, h, eta, exponent, float(table[1][-1]))

    @property
    def via_times(self) -> np.ndarray:
        """Times of P1, of the points at eta h on the way up and down, of P3 and P5."""
        theta = brentq(lambda t: self._xy(np.array([t]))[1][0] - self.eta, 0.0, 0.5 * math.pi)
        fraction = self._arc(np.array([theta]))[0] / self.length
        x = brentq(lambda x: npoly.polyval(x, LAW_4567) - fraction, 0.0, 0.5)
        return np.array([0.0, x, 0.5, 1.0 - x, 1.0])

    def _xy(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return X = 2u/b - 1 and Y = v/h on the curve at the angle theta."""
        n = self.exponent
        c, s = np.cos(theta), np.sin(theta)
        rho = (np.abs(c) ** n + np.abs(s) ** n) ** (-1.0 / n)
        return -c * rho, s * rho

    def _speed(self, theta: np.ndarray) -> np.ndarray:
        """|dr / dtheta| [m/rad]."""
        return _lame_speed(theta, self.b, self.h, self.exponent)

    def _arc(self, theta: np.ndarray) -> np.ndarray:
        """Arc length [m] from P1 to the angle theta."""
        nodes, sigma = _arc_table(self.b, self.h, self.exponent)
        cell = np.clip(np.searchsorted(nodes, theta, side='right') - 1, 0, nodes.size - 2)
        start = nodes[cell]
        x, w = _GAUSS
        half = 0.5 * (theta - start)
        points = start[:, None] + half[:, None] * (x[None, :] + 1.0)
        return sigma[cell] + half * (self._speed(points) @ w)

    def _theta_of_arc(self, arc: np.ndarray) -> np.ndarray:
        nodes, sigma = _arc_table(self.b, self.h, self.exponent)
        theta = np.interp(arc, sigma, nodes)
        for _ in range(4):
            theta = theta - (self._arc(theta) - arc) / self._speed(theta)
        return np.clip(theta, 0.0, math.pi)

    def _geometry(self, u: np.ndarray, v: np.ndarray):
        """Return unit tangent, left normal, signed curvature and its arc derivative."""
        n, b, h = self.exponent, self.b, self.h
        x, y = 2.0 * u / b - 1.0, np.maximum(v / h, 0.0)
        ax, ay = np.abs(x), y
        fu = n * ax ** (n - 1) * np.sign(x) * (2.0 / b)
        fv = n * ay ** (n - 1) / h
        fuu = n * (n - 1) * ax ** (n - 2) * (2.0 / b) ** 2
        fvv = n * (n - 1) * ay ** (n - 2) / h ** 2
        fuuu = n * (n - 1) * (n - 2) * ax ** (n - 3) * np.sign(x) * (2.0 / b) ** 3
        fvvv = n * (n - 1) * (n - 2) * ay ** (n - 3) / h ** 3
        g = np.hypot(fu, fv)
        tangent = np.stack([fv, -fu], axis=-1) / g[..., None]
        normal = np.stack([fu, fv], axis=-1) / g[..., None]
        top = fuu * fv ** 2 + fvv * fu ** 2
        bottom = g ** 3
        kappa = -top / bottom
        dtop = np.stack([fuuu * fv ** 2 + 2.0 * fvv * fu * fuu,
                         2.0 * fuu * fv * fvv + fvvv * fu ** 2], axis=-1)
        dbottom = np.stack([3.0 * g * fu * fuu, 3.0 * g * fv * fvv], axis=-1)
        grad = -(dtop * bottom[..., None] - top[..., None] * dbottom) / bottom[..., None] ** 2
        dkappa = np.sum(grad * tangent, axis=-1)
        return tangent, normal, kappa, dkappa

    def sample(self, tau: np.ndarray, max_order: int) -> np.ndarray:
        """Evaluate derivatives 0..max_order (<= 3) of (s_u, v), shape (N, R + 1, 2)."""
        if max_order > self.max_order:
            raise InvalidRequestError('derivative order', max_order, '[0, 3] for the Lame curve')
        tau = np.asarray(tau, dtype=float)
        law = [npoly.polyval(tau, c) for c in _law_derivatives()]
        s0, s1, s2, s3 = (self.length * value for value in law)
        theta = self._theta_of_arc(s0)
        x, y = self._xy(theta)
        u, v = 0.5 * self.b * (x + 1.0), self.h * y
        out = np.zeros((tau.size, max_order + 1, 2))
        out[:, 0, 0], out[:, 0, 1] = u, v
        if max_order >= 1:
            t, nrm, k, dk = self._geometry(u, v)
            derivatives = [
                s1[:, None] * t,
                s2[:, None] * t + (s1 ** 2 * k)[:, None] * nrm,
                (s3 - k ** 2 * s1 ** 3)[:, None] * t
                + (3.0 * s1 * s2 * k + s1 ** 3 * dk)[:, None] * nrm,
            ]
            for r in range(1, max_order + 1):
                out[:, r] = derivatives[r - 1]
        out[..., 0] /= self.b
        return out

    def _norm(self, tau: np.ndarray, scale: tuple[float, float], order: int) -> np.ndarray:
        values = self.sample(np.atleast_1d(tau), order)[:, order] * np.asarray(scale)
        return np.hypot(values[:, 0], values[:, 1])

    def peaks(self, scale: tuple[float, float], orders: tuple[int, ...]) -> np.ndarray:
        """Peaks on a 4001-point grid refined by bounded scalar search."""
        grid = np.linspace(0.0, 1.0, 4001)
        out = []
        for order in orders:
            values = self._norm(grid, scale, order)
            i = int(np.argmax(values))
            lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
            found = minimize_scalar(lambda t: -self._norm(t, scale, order)[0], bounds=(lo, hi),
                                    method='bounded', options={'xatol': 1e-12})
            out.append(max(values[i], -found.fun))
        return np.array(out)

    def stats(self, scale: tuple[float, float], orders: tuple[int, ...]
              ) -> tuple[np.ndarray, np.ndarray]:
        """(peaks, rms) of the scaled derivative norms."""
        return self.peaks(scale, orders), np.array([self.rms(scale, r) for r in orders])

    def rms(self, scale: tuple[float, float], order: int) -> float:
        """RMS by composite Simpson quadrature on 4001 points."""
        grid = np.linspace(0.0, 1.0, 4001)
        squared = self._norm(grid, scale, order) ** 2
        weights = np.ones(grid.size)
        weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
        return math.sqrt(float(np.sum(weights * squared)) * (grid[1] - grid[0]) / 3.0)


_GAUSS = np.polynomial.legendre.leggauss(12)


def _lame_speed(theta: np.ndarray, b: float, h: float, n: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    ac, as_ = np.abs(c), np.abs(s)
    g = ac ** n + as_ ** n
    dg = n * (ac ** (n - 1) * np.sign(c) * (-s) + as_ ** (n - 1) * np.sign(s) * c)
    rho = g ** (-1.0 / n)
    drho = -(1.0 / n) * g ** (-1.0 / n - 1.0) * dg
    dx = s * rho - c * drho
    dy = c * rho + s * drho
    return np.hypot(0.5 * b * dx, h * dy)


@functools.lru_cache(maxsize=32)
def _arc_table(b: float, h: float, n: float) -> tuple[np.ndarray, np.ndarray]:
    """Angles and cumulative arc length [m] on 2048 cells split at the top (theta = pi/2)."""
    nodes = np.concatenate([np.linspace(0.0, 0.5 * math.pi, 1025),
                            np.linspace(0.5 * math.pi, math.pi, 1025)[1:]])
    x, w = _GAUSS
    half = 0.5 * np.diff(nodes)
    points = nodes[:-1, None] + half[:, None] * (x[None, :] + 1.0)
    cells = half * (_lame_speed(points, b, h, n) @ w)
    sigma = np.concatenate([[0.0], np.cumsum(cells)])
    for array in (nodes, sigma):
        array.setflags(write=False)
    return nodes, sigma


@functools.lru_cache(maxsize=1)
def _law_derivatives() -> tuple[np.ndarray, ...]:
    out = [LAW_4567]
    for _ in range(3):
        out.append(npoly.polyder(out[-1]))
    return tuple(out)
