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


"""The quintic B-spline profile against independent references (Eqs. 3-16)."""

from bspline_pnp.common.errors import InvalidRequestError
from bspline_pnp.motion.bspline_profile import basis_power_coeffs, BSplineProfile, \
    collocation_matrix, DEGREE, knot_vector, N_CONTROL
from bspline_pnp.motion.path import U_VIA
from bspline_pnp.motion.ppoly import PiecewisePolynomial
from exact_bspline import ExactSpline
from helpers import continuity_gaps
import numpy as np
import pytest
from scipy.interpolate import BSpline


CASES = [(0.31, 0.12, 28.0, 0.5), (0.05, 0.9, 3.0, 0.2), (0.8, 0.03, 60.0, 0.9)]


def _profile(k1, k2, lam, eta):
    v = np.array([0.0, eta, 1.0, eta, 0.0]) / lam
    return BSplineProfile.create(k1, k2, np.stack([U_VIA, v], axis=1))


def test_knot_vector_is_eq14():
    knots = knot_vector(0.31, 0.12)
    expected = [0] * 6 + [0.31 * 0.12 / 2, 0.155, 0.5, 1 - 0.155, 1 - 0.31 * 0.12 / 2] + [1] * 6
    np.testing.assert_allclose(knots, expected, rtol=0, atol=1e-15)


#: Unit roundoff of doubles, and of the extended precision the refinement's residual uses.
U = np.finfo(float).eps / 2
U_EXTENDED = np.finfo(np.longdouble).eps / 2
#: Rounding operations between the control points and one value, each bounded by u times
#: ``_majorant``: about 100 (five levels of the derivative recursion over the support, the
#: power-basis conversion, Horner's rule of degree 5), with a margin of 10.
OPERATIONS = 1024


def _majorant(knots, control, order):
    r"""Largest magnitude met on the way to an order-r value, per axis, shape (d,).

    The r-th derivative of a degree-5 spline has the control points of r nested divided
    differences, :math:`p (Q_i - Q_{i-1}) / (t_{i+p} - t_i)` at each level (de Boor);
    with absolute values and sums in place of differences this bounds every intermediate
    of an evaluation, however the knot spans magnify (k1 or k2 near 0 or 1).
    """
    d = np.abs(np.asarray(control, dtype=float))
    for level in range(1, order + 1):
        degree = DEGREE - level + 1
        width = knots[1 + degree:d.shape[0] + degree] - knots[1:d.shape[0]]
        safe = np.where(width > 0, width, 1.0)[:, None]  # an empty span carries nothing
        d = np.where(width[:, None] > 0, degree * (d[1:] + d[:-1]) / safe, 0.0)
    return np.max(d, axis=0)


def _absolute_basis(knots, tau, order):
    r"""Return the magnitudes Horner's rule meets in the power basis, shape (tau.size, 11).

    For each basis function on the span of each tau, the sum over k of
    :math:`|b_{ijk}| k!/(k-r)! |x|^{k-r}`. At a knot either span may be the one
    evaluated, so the larger counts.
    """
    basis = np.abs(basis_power_coeffs(knots))  # (11, spans, 6), lowest power first
    breaks = knots[DEGREE:N_CONTROL + 1]
    powers = np.arange(DEGREE + 1)
    falling = np.ones(DEGREE + 1)
    for q in range(order):
        falling = falling * np.maximum(powers - q, 0)
    out = np.zeros((tau.size, N_CONTROL))
    for side in (-1, 1):
        nudged = tau + side * 8 * np.finfo(float).eps
        index = np.clip(np.searchsorted(breaks, nudged, side='right') - 1, 0, breaks.size - 2)
        terms = falling * np.abs(tau - breaks[index])[:, None] ** np.maximum(powers - order, 0)
        out = np.maximum(out, np.einsum('itk,tk->ti', basis[:, index, :], terms))
    return out


def _bound(knots, tau, control, order, relative_error=0.0):
    """Bound the rounding of order-r values from control points known to ``relative_error``.

    The larger of the two majorants (de Boor's divided differences, the power basis), for
    the control points' own magnitudes and for their uncertainty.
    """
    ones = np.ones_like(np.asarray(control, dtype=float))
    absolute = _absolute_basis(knots, tau, order)

    def majorant(values):
        return np.maximum(_majorant(knots, values, order)[None, :], absolute @ np.abs(values))
    return OPERATIONS * U * majorant(control) + relative_error * np.max(
        np.abs(control), axis=0) * majorant(ones)


def _curve_from_control_points(knots, control):
    """Our piecewise power-basis evaluation of the B-spline with the given control points."""
    coeffs = np.einsum('ijk,id->jkd', basis_power_coeffs(knots), control)
    return PiecewisePolynomial.from_arrays(knots[DEGREE:N_CONTROL + 1], coeffs)


def _condition(profile):
    """Condition number of Eq. 10's matrix (infinity norm)."""
    return np.linalg.cond(collocation_matrix(profile.knots, basis_power_coeffs(profile.knots)),
                          np.inf)


@pytest.mark.parametrize('k1, k2, lam, eta', CASES)
def test_our_evaluation_matches_scipy_bspline_on_the_same_control_points(k1, k2, lam, eta):
    # The same control points in both, so only the evaluation is compared: its rounding
    # error is bounded by ``_bound`` whatever the CPU, and however ill-conditioned Eq. 10
    # is for these k1, k2.
    profile = _profile(k1, k2, lam, eta)
    control = profile.control_points
    ours = _curve_from_control_points(profile.knots, control)
    reference = BSpline(profile.knots, control, 5)
    tau = np.linspace(0.0, 1.0, 2001)
    for order in range(5):
        error = np.abs(ours.evaluate(tau, order) - reference(tau, order))
        assert np.all(error <= _bound(profile.knots, tau, control, order)), order


@pytest.mark.parametrize('k1, k2, lam, eta', CASES)
def test_the_kernel_spline_is_the_eq10_spline_within_its_conditioning(k1, k2, lam, eta):
    # The planner's kernel solves the same interpolation span by span. Two stable solves of
    # one problem agree to about n * cond(A) * u relative to the control points.
    profile = _profile(k1, k2, lam, eta)
    control = profile.control_points
    tau = np.linspace(0.0, 1.0, 2001)
    relative = N_CONTROL * _condition(profile) * U
    for order in range(5):
        error = np.abs(profile.evaluate(tau, order)
                       - BSpline(profile.knots, control, 5)(tau, order))
        assert np.all(error <= _bound(profile.knots, tau, control, order, relative)), order


@pytest.mark.parametrize('k1, k2, lam, eta', CASES[:2])
def test_matches_exact_rational_reference(k1, k2, lam, eta):
    profile = _profile(k1, k2, lam, eta)
    exact_u = ExactSpline(k1, k2, U_VIA)
    exact_v = ExactSpline(k1, k2, profile.via[:, 1])
    exact = np.array([[float(q) for q in exact_u.control], [float(q) for q in exact_v.control]]).T
    # One step of refinement with the residual in extended precision (``_refined_solve``),
    # from a first solution within n * cond * u: the error is at most about
    # cond * u * (n * cond * u) + cond * u_extended + u relative to max |Q| (iterative
    # refinement, Higham, Accuracy and Stability of Numerical Algorithms, ch. 12), times 10.
    condition = _condition(profile)
    relative = 10 * (condition * U * N_CONTROL * condition * U + condition * U_EXTENDED + U)
    scale = np.max(np.abs(exact), axis=0)
    assert np.all(np.abs(profile.control_points - exact) <= relative * scale)
    # The kernel's values against the exact spline: control points within n * cond * u,
    # carried through the derivative recursion, plus the evaluation's own rounding.
    tau = np.array([0.0, 0.013, 0.1, 0.333, 0.5, 0.71, 0.9, 0.999, 1.0])
    for order in range(5):
        ours = profile.evaluate(tau, order)
        reference = np.array([[float(exact_u(t, order)), float(exact_v(t, order))] for t in tau])
        bound = _bound(profile.knots, tau, exact, order, N_CONTROL * condition * U)
        assert np.all(np.abs(ours - reference) <= bound), order


@pytest.mark.parametrize('k1, k2, lam, eta', CASES)
def test_passes_via_points_with_zero_end_derivatives(k1, k2, lam, eta):
    profile = _profile(k1, k2, lam, eta)
    np.testing.assert_allclose(profile.evaluate(profile.via_times), profile.via, atol=1e-14)
    for order in (1, 2, 3):
        ends = profile.evaluate(np.array([0.0, 1.0]), order)
        scale = np.max(np.abs(profile.evaluate(np.linspace(0, 1, 501), order)))
        assert np.all(np.abs(ends) <= 1e-11 * scale), order


@pytest.mark.parametrize('k1, k2, lam, eta', CASES)
def test_c4_continuity_at_every_interior_knot(k1, k2, lam, eta):
    assert np.all(continuity_gaps(_profile(k1, k2, lam, eta).curve, 4) <= 1e-11)


def test_fifth_derivative_jumps_at_knots():
    curve = _profile(0.31, 0.12, 28.0, 0.5).curve
    fifth = curve.derivative_coeffs(5)[:, 0, :]
    assert np.min(np.max(np.abs(np.diff(fifth, axis=0)), axis=1)) > 1.0


@pytest.mark.parametrize('name, k1, k2', [('k1', 0.0, 0.1), ('k1', 1.0, 0.1), ('k2', 0.3, 0.0),
                                          ('k2', 0.3, float('nan')), ('k1', float('inf'), 0.1)])
def test_factor_outside_open_unit_interval_is_rejected(name, k1, k2):
    with pytest.raises(InvalidRequestError) as error:
        BSplineProfile.create(k1, k2, np.zeros(5))
    assert error.value.name == name
    assert '(0, 1)' in str(error.value)


def test_via_with_nan_is_rejected():
    with pytest.raises(InvalidRequestError, match='via point'):
        BSplineProfile.create(0.3, 0.1, [0.0, np.nan, 1.0, 0.5, 0.0])


def _range_by_roots(curve, channel):
    # the reference: every real root of the derivative in each span, by numpy's polyroots
    values = []
    for j in range(len(curve.breaks) - 1):
        width = curve.breaks[j + 1] - curve.breaks[j]
        row = curve.coeffs[j, :, channel]
        candidates = [0.0, width]
        derivative = np.trim_zeros(row[1:] * np.arange(1, len(row)), 'b')
        if derivative.size > 1:
            candidates += [r.real for r in np.polynomial.polynomial.polyroots(derivative)
                           if abs(r.imag) < 1e-7 and 0.0 < r.real < width]
        values += list(np.polynomial.polynomial.polyval(np.array(candidates), row))
    return min(values), max(values)


def test_the_channel_range_is_the_extreme_of_every_span():
    # Random quintic curves with many wiggles, a degenerate (lower-degree) span and the
    # B-spline profiles of the table: the compiled range against the roots found by numpy
    # and against dense sampling (which can only fall inside it).
    rng = np.random.default_rng(30)
    curves = [BSplineProfile.create(k1, k2, np.column_stack(
                  [U_VIA, [0.0, 0.1 * eta, 0.3, 0.1 * eta, 0.0]])).curve
              for k1, k2, eta in rng.uniform([0.05, 0.05, 0.2], [0.45, 0.45, 0.8], (20, 3))]
    for _ in range(40):
        breaks = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 1.0, 5)), [1.0]])
        coeffs = rng.normal(size=(6, 6, 2)) * rng.uniform(0.1, 10.0, (1, 6, 1))
        coeffs[2, 4:, 1] = 0.0  # a cubic span on the second channel
        curves.append(PiecewisePolynomial(breaks, coeffs))
    for curve in curves:
        dense = curve.sample(np.linspace(0.0, 1.0, 20001), 0)[:, 0, :]
        for channel in (0, 1):
            low, high = curve.channel_range(channel)
            expected = _range_by_roots(curve, channel)
            scale = max(abs(expected[0]), abs(expected[1]), 1e-12)
            assert low == pytest.approx(expected[0], abs=1e-12 * scale)
            assert high == pytest.approx(expected[1], abs=1e-12 * scale)
            assert low <= dense[:, channel].min() + 1e-12 * scale
            assert high >= dense[:, channel].max() - 1e-12 * scale
