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


"""Exact indices of piecewise polynomials against slow references (Eqs. 18-19)."""

from bspline_pnp.optimizer import shape_profile
from bspline_pnp.ppoly import norm_peaks_by_roots, PiecewisePolynomial
import numpy as np
import pytest


def test_peaks_match_companion_matrix_roots_on_random_profiles():
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(200):
        k1, k2 = rng.uniform(0.02, 0.98, 2)
        curve = shape_profile(k1, k2, rng.uniform(1.0, 80.0), rng.uniform(0.05, 0.95)).curve
        peaks, _ = curve.norm_peaks((1, 2, 3))
        reference = np.array([norm_peaks_by_roots(curve, r) for r in (1, 2, 3)])
        worst = max(worst, float(np.max(np.abs(peaks - reference) / reference)))
    assert worst <= 1e-12


def test_peak_is_never_below_a_dense_grid():
    curve = shape_profile(0.31, 0.12, 28.0, 0.5).curve
    tau = np.linspace(0.0, 1.0, 200001)
    peaks, where = curve.norm_peaks((1, 2, 3))
    for i, order in enumerate((1, 2, 3)):
        dense = np.linalg.norm(curve.evaluate(tau, order), axis=1)
        assert peaks[i] >= dense.max() * (1 - 1e-15)
        assert peaks[i] - dense.max() <= 1e-6 * peaks[i]
        assert np.linalg.norm(curve.evaluate(np.array([where[i]]), order)) == \
            pytest.approx(peaks[i], rel=1e-12)


def test_rms_is_closed_form_integral():
    curve = shape_profile(0.31, 0.12, 28.0, 0.5).curve
    tau = np.linspace(0.0, 1.0, 400001)
    for order in (2, 3):
        squared = np.sum(curve.evaluate(tau, order) ** 2, axis=1)
        assert curve.norm_rms(order) == pytest.approx(
            np.sqrt(np.trapezoid(squared, tau)), rel=1e-8)


def test_peak_at_a_break_between_two_linear_pieces():
    curve = PiecewisePolynomial.from_arrays(np.array([0.0, 0.5, 1.0]),
                                            np.array([[[0.0], [2.0]], [[1.0], [-1.0]]]))
    peaks, where = curve.norm_peaks((0,))
    assert peaks[0] == pytest.approx(1.0) and where[0] == pytest.approx(0.5)
