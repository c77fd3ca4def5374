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


"""The paper's comparison profiles: continuity, via points and exact derivatives."""

from bspline_pnp.common.errors import InvalidRequestError
from bspline_pnp.motion.baselines import LameProfile, PiecewisePolyProfile
from bspline_pnp.motion.path import local_frame
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
from helpers import continuity_gaps
import numpy as np
import pytest


def test_piecewise_is_c3_and_rests_at_both_ends():
    frame = local_frame([0, 0, 0], [0.7, 0, 0], 0.025, 0.5)
    profile = PiecewisePolyProfile.create(frame.v_via)
    assert np.all(continuity_gaps(profile.curve, 3) <= 1e-10)
    samples = profile.sample(np.array([0.0, 1.0]), 3)
    np.testing.assert_allclose(samples[:, 1:], 0.0, atol=1e-9)
    np.testing.assert_allclose(samples[:, 0], [[0.0, 0.0], [1.0, 0.0]], atol=1e-12)
    assert profile.sample(np.array([0.5]), 0)[0, 0] == pytest.approx([0.5, 0.025])


def test_piecewise_passes_p2_when_u_starts_and_holds_the_height():
    # tau_v / tau_u = 0.35, 2 (tau_v + tau_u) = 1: v rises over [0, 2 tau_v], passing
    # P2 = (0, eta h) at tau_v, where u starts; it holds h until 1 - 2 tau_v.
    frame = local_frame([0, 0, 0], [0.7, 0, 0], 0.025, 0.5)
    profile = PiecewisePolyProfile.create(frame.v_via)
    tau_u = 0.5 / 1.35
    tau_v = 0.35 * tau_u
    np.testing.assert_allclose(profile.via_times, [0.0, tau_v, 0.5, 1 - tau_v, 1.0])
    at = profile.sample(np.array([tau_v, 2 * tau_v, 0.5, 1 - 2 * tau_v, 1 - tau_v]), 1)
    np.testing.assert_allclose(at[:, 0, 1], [0.0125, 0.025, 0.025, 0.025, 0.0125], atol=1e-15)
    np.testing.assert_allclose(at[[0, 4], 0, 0], [0.0, 1.0], atol=1e-15)
    assert at[0, 1, 0] == 0.0 and at[1, 1, 0] > 0.0  # u starts at tau_v
    with pytest.raises(InvalidRequestError):
        PiecewisePolyProfile.create(frame.v_via, tau_ratio=1.5)


def test_lame_derivatives_match_finite_differences_away_from_the_top():
    profile = LameProfile.create(0.7, 0.025, 0.5)
    tau = np.linspace(0.0, 1.0, 100001)
    values = profile.sample(tau, 3)
    step = tau[1] - tau[0]
    away = np.abs(tau - 0.5) > 0.002
    for order in (1, 2, 3):
        numeric = np.gradient(values[:, order - 1], step, axis=0)
        scale = np.max(np.abs(values[:, order]), axis=0)
        error = np.abs(numeric - values[:, order])[5:-5][away[5:-5]]
        assert np.all(error <= 1e-4 * scale), order


def test_lame_stays_on_its_curve_and_ends_at_rest():
    profile = LameProfile.create(0.7, 0.025, 0.5)
    tau = np.linspace(0.0, 1.0, 1001)
    position = profile.sample(tau, 0)[:, 0]
    x, y = 2.0 * position[:, 0] - 1.0, position[:, 1] / 0.025
    np.testing.assert_allclose(np.abs(x) ** 3 + np.abs(y) ** 3, 1.0, atol=1e-9)
    ends = profile.sample(np.array([0.0, 1.0]), 3)[:, 1:]
    np.testing.assert_allclose(ends, 0.0, atol=1e-9)


def test_lame_refuses_different_heights():
    with pytest.raises(InvalidRequestError, match='Lame'):
        plan([0, 0, 0], [0.5, 0, 0.05], 0.03, PAPER_LIMITS, method='lame')
