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


"""A slow, plainly correct B-spline in exact rational arithmetic (the test reference).

Cox-de Boor (Eq. 4) on Fractions, the derivative of a basis function by its own
recursion, and Eq. 10 solved by Gaussian elimination without rounding.
"""

from fractions import Fraction


def basis(knots, i, p, x, right_end):
    """N_{i,p}(x); at the right end the last non-empty span is closed."""
    if p == 0:
        if knots[i] <= x < knots[i + 1]:
            return Fraction(1)
        if right_end and x == knots[i + 1] and knots[i] < knots[i + 1] \
                and all(k == knots[i + 1] for k in knots[i + 1:]):
            return Fraction(1)
        return Fraction(0)
    out = Fraction(0)
    if knots[i + p] != knots[i]:
        out += (x - knots[i]) / (knots[i + p] - knots[i]) * basis(knots, i, p - 1, x, right_end)
    if knots[i + p + 1] != knots[i + 1]:
        out += (knots[i + p + 1] - x) / (knots[i + p + 1] - knots[i + 1]) \
            * basis(knots, i + 1, p - 1, x, right_end)
    return out


def basis_derivative(knots, i, p, x, order, right_end):
    """Return the order-th derivative of N_{i,p} at x."""
    if order == 0:
        return basis(knots, i, p, x, right_end)
    out = Fraction(0)
    if knots[i + p] != knots[i]:
        out += p / (knots[i + p] - knots[i]) \
            * basis_derivative(knots, i, p - 1, x, order - 1, right_end)
    if knots[i + p + 1] != knots[i + 1]:
        out -= p / (knots[i + p + 1] - knots[i + 1]) \
            * basis_derivative(knots, i + 1, p - 1, x, order - 1, right_end)
    return out


def solve(matrix, rhs):
    """Exact Gaussian elimination with pivoting on non-zero entries."""
    n = len(matrix)
    a = [row[:] + [b] for row, b in zip(matrix, rhs)]
    for col in range(n):
        pivot = next(r for r in range(col, n) if a[r][col] != 0)
        a[col], a[pivot] = a[pivot], a[col]
        for r in range(n):
            if r != col and a[r][col] != 0:
                f = a[r][col] / a[col][col]
                a[r] = [x - f * y for x, y in zip(a[r], a[col])]
    return [a[r][n] / a[r][r] for r in range(n)]


class ExactSpline:
    """The profile of Eqs. 3-16 for one axis, exactly, from float k1, k2 and via values."""

    def __init__(self, k1, k2, via):
        k1, k2 = Fraction(k1), Fraction(k2)
        half = Fraction(1, 2)
        inner = [half * k1 * k2, half * k1, half, 1 - half * k1, 1 - half * k1 * k2]
        self.knots = [Fraction(0)] * 6 + inner + [Fraction(1)] * 6
        n = 11
        rows = []
        for x in (Fraction(0), self.knots[7], self.knots[8], self.knots[9], Fraction(1)):
            rows.append([basis(self.knots, i, 5, x, x == 1) for i in range(n)])
        for x in (Fraction(0), Fraction(1)):
            for order in (1, 2, 3):
                rows.append([basis_derivative(self.knots, i, 5, x, order, x == 1)
                             for i in range(n)])
        rows = rows[:5] + [rows[5], rows[6], rows[7], rows[8], rows[9], rows[10]]
        rhs = [Fraction(v) for v in via] + [Fraction(0)] * 6
        self.control = solve(rows, rhs)

    def __call__(self, x, order=0):
        """Exact value of the order-th derivative at x (a float or Fraction)."""
        x = Fraction(x)
        return sum(q * basis_derivative(self.knots, i, 5, x, order, x == 1)
                   for i, q in enumerate(self.control))
