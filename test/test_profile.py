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
from bspline_pnp.motion.bspline_profile import BSplineProfile, knot_vector
from bspline_pnp.motion.path import U_VIA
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


@pytest.mark.parametrize('k1, k2, lam, eta', CASES)
def test_matches_scipy_bspline_with_eq10_control_points(k1, k2, lam, eta):
    profile = _profile(k1, k2, lam, eta)
    reference = BSpline(profile.knots, profile.control_points, 5)
    tau = np.linspace(0.0, 1.0, 2001)
    # Rounding the control points to doubles alone costs scipy's higher derivatives
    # accuracy (differences of nearby Q over small knot spans): about 1e-11 relative at
    # orders 2-4, measured against the exact reference. Orders 0-1 are compared at 1e-12.
    for order, tolerance in enumerate((1e-12, 1e-12, 1e-10, 1e-10, 1e-10)):
        ours = profile.evaluate(tau, order)
        theirs = reference(tau, order)
        scale = np.max(np.abs(theirs), axis=0)
        assert np.all(np.abs(ours - theirs) <= tolerance * scale + 1e-15), order


@pytest.mark.parametrize('k1, k2, lam, eta', CASES[:2])
def test_matches_exact_rational_reference(k1, k2, lam, eta):
    profile = _profile(k1, k2, lam, eta)
    exact_u = ExactSpline(k1, k2, U_VIA)
    exact_v = ExactSpline(k1, k2, profile.via[:, 1])
    np.testing.assert_allclose(profile.control_points[:, 0],
                               [float(q) for q in exact_u.control], rtol=0, atol=1e-12)
    tau = np.array([0.0, 0.013, 0.1, 0.333, 0.5, 0.71, 0.9, 0.999, 1.0])
    for order in range(5):
        ours = profile.evaluate(tau, order)
        reference = np.array([[float(exact_u(t, order)), float(exact_v(t, order))] for t in tau])
        scale = np.max(np.abs(profile.evaluate(np.linspace(0, 1, 501), order)), axis=0)
        assert np.all(np.abs(ours - reference) <= 1e-12 * scale + 1e-15), order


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
