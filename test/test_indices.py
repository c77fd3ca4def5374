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

from bspline_pnp.motion.optimizer import shape_profile
from bspline_pnp.motion.ppoly import norm_peaks_by_roots, PiecewisePolynomial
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


@pytest.mark.parametrize('k1, k2, lam, eta', [
    # The jerk peak lies 0.011 span widths before a knot, next to a near-flat end: the
    # grid maximum is one node away and the end slope alone does not show the maximum.
    (0.589785956931245, 0.540200091429759, 8.423713133372381, 0.23929188514570401),
    (0.629817136543725, 0.196533820649304, 5.887368034353557, 0.42036514114817736)])
def test_peaks_next_to_a_knot_are_found(k1, k2, lam, eta):
    curve = shape_profile(k1, k2, lam, eta).curve
    peaks, _ = curve.norm_peaks((1, 2, 3))
    reference = np.array([norm_peaks_by_roots(curve, r) for r in (1, 2, 3)])
    np.testing.assert_allclose(peaks, reference, rtol=1e-12, atol=0)


def test_compiled_sampling_matches_horner_evaluation_in_any_order():
    curve = shape_profile(0.31, 0.12, 28.0, 0.5).curve
    rng = np.random.default_rng(3)
    tau = np.concatenate([[0.0, 1.0, 0.5, 0.155], rng.uniform(0.0, 1.0, 300)])
    sampled = curve.sample(tau, 4)
    for order in range(5):
        np.testing.assert_allclose(sampled[:, order], curve.evaluate(tau, order),
                                   rtol=1e-12, atol=1e-12 * np.max(np.abs(sampled[:, order])))


def test_norm_stats_scale_matches_a_scaled_copy():
    curve = shape_profile(0.31, 0.12, 28.0, 0.5).curve
    scaled = PiecewisePolynomial(curve.breaks, curve.coeffs * np.array([0.7, 1.0]))
    direct = curve.norm_stats((1, 2, 3), (0.7, 1.0))
    copied = scaled.norm_stats((1, 2, 3))
    for a, b in zip(direct, copied):
        np.testing.assert_allclose(a, b, rtol=1e-14)
    with pytest.raises(ValueError, match='scale needs 2 values'):
        curve.norm_stats((1,), (1.0, 2.0, 3.0))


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
