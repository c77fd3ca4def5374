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


"""The plan facade: geometry, special moves and typed errors for bad input."""

import math

from bspline_pnp.common.errors import BsplinePnpError, DomainError, InvalidRequestError
from bspline_pnp.motion.indices import compute_indices
from bspline_pnp.motion.lookup import default_table, paper_table
from bspline_pnp.motion.planner import plan, sample_times
from bspline_pnp.motion.timing import CartesianLimits, cycle_time, PAPER_LIMITS
import numpy as np
import pytest


def test_plan_is_frozen_and_read_only(eac):
    result = plan(eac['start'], eac['goal'], eac['height'], PAPER_LIMITS)
    with pytest.raises(AttributeError):
        result.lam = 3.0
    with pytest.raises(ValueError):
        result.samples.position[0, 0] = 1.0


def test_samples_start_and_end_at_rest_on_the_via_points(eac):
    result = plan(eac['start'], eac['goal'], eac['height'], PAPER_LIMITS, period=1e-3)
    s = result.samples
    assert np.all(np.diff(s.t) > 0) and s.t[-1] == result.T and s.t[0] == 0.0
    np.testing.assert_allclose(s.position[[0, -1]], [eac['start'], eac['goal']], atol=1e-12)
    for array in (s.velocity, s.acceleration, s.jerk):
        np.testing.assert_allclose(array[[0, -1]], 0.0, atol=1e-6)
    at_via = result.evaluate(result.via_times)
    np.testing.assert_allclose(at_via.position, result.via_points, atol=1e-12)
    np.testing.assert_allclose(result.via_points[:, 2], [0, 0.0125, 0.025, 0.0125, 0], atol=1e-15)


@pytest.mark.parametrize('method', ['bspline', 'piecewise'])
def test_compiled_sampling_matches_the_profile_mapped_by_eq_1(method):
    result = plan([0.1, -0.2, -0.8, 0.3], [0.5, 0.1, -0.75, -0.4], 0.04, PAPER_LIMITS,
                  period=7e-4, method=method)
    s, frame, duration = result.samples, result.frame, result.T
    local = result.profile.sample(s.t / duration, 3) * (duration ** -np.arange(4.0))[:, None]
    axis_u = frame.b * np.array([math.cos(frame.gamma), math.sin(frame.gamma), 0.0])
    for order, values in enumerate((s.position, s.velocity, s.acceleration, s.jerk)):
        expected = np.outer(local[:, order, 0], axis_u)
        expected[:, 2] += local[:, order, 1]
        if order == 0:
            expected += frame.origin
        scale = np.max(np.abs(expected)) + 1.0
        np.testing.assert_allclose(values, expected, rtol=0, atol=1e-12 * scale)
    yaw = result.yaw_change * local[:, :, 0]
    yaw[:, 0] += result.yaw_start
    np.testing.assert_allclose(np.stack([s.yaw, s.yaw_rate, s.yaw_acceleration, s.yaw_jerk], 1),
                               yaw, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s.phase, local[:, :, 0], rtol=1e-12, atol=1e-9)


def test_heading_and_base_frame_transform():
    result = plan([0.1, 0.2, -0.8], [0.1, 0.6, -0.8], 0.05, PAPER_LIMITS)
    assert result.frame.gamma == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(result.samples.position[:, 0], 0.1, atol=1e-12)
    assert result.lam == pytest.approx(0.4 / 0.05)


def test_different_pick_and_place_heights_keep_rest_and_clearance():
    result = plan([0, 0, 0], [0.4, 0, 0.06], 0.03, PAPER_LIMITS)
    assert result.frame.v_via[2] == pytest.approx(0.09)
    assert result.lam == pytest.approx(0.4 / (0.09 - 0.03))
    dense = result.evaluate(np.linspace(0, result.T, 5001))
    # P3 is passed at v3 = 0.09; with unequal ends the spline's top is not exactly at P3,
    # so it may rise a little above it (documented), never stay below.
    assert 0.09 <= dense.position[:, 2].max() <= 0.09 + 0.05 * 0.03
    np.testing.assert_allclose(dense.velocity[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(dense.position[-1], [0.4, 0, 0.06], atol=1e-12)


def test_yaw_moves_the_shorter_way_round_along_the_u_profile():
    result = plan([0, 0, 0, math.radians(170)], [0.3, 0, 0, math.radians(-170)], 0.03,
                  PAPER_LIMITS)
    assert result.yaw_change == pytest.approx(math.radians(20))
    assert result.samples.yaw[-1] == pytest.approx(math.radians(190))
    progress = (result.samples.yaw - result.yaw_start) / result.yaw_change
    u = result.samples.position[:, 0] / 0.3
    np.testing.assert_allclose(progress, u, atol=1e-12)


def test_yaw_limit_can_set_the_cycle_time():
    limits = CartesianLimits(10.0, 160.0, yaw_rate_max=1.0)
    result = plan([0, 0, 0, 0.0], [0.3, 0, 0, 3.0], 0.03, limits)
    assert result.binding_limit == 'yaw_rate'
    assert np.max(np.abs(result.evaluate(np.linspace(0, result.T, 20001)).yaw_rate)) <= 1.0


def test_jerk_limit_sets_the_cycle_time(eac):
    limits = CartesianLimits(10.0, 160.0, j_max=2000.0)
    result = plan(eac['start'], eac['goal'], eac['height'], limits)
    assert result.binding_limit == 'jerk'
    assert result.T == pytest.approx((result.indices.j_max * 0.7 / 2000.0) ** (1 / 3), rel=1e-8)


def test_start_equal_to_goal_is_a_documented_no_motion_plan():
    result = plan([0.1, 0, -0.9, 0.2], [0.1, 0, -0.9, 0.2], 0.03, PAPER_LIMITS)
    assert result.T == 0.0 and result.binding_limit == 'none' and result.method == 'none'
    assert result.samples.t.tolist() == [0.0]
    np.testing.assert_allclose(result.samples.position, [[0.1, 0, -0.9]])


def test_a_vertical_only_move_is_planned_from_the_default_table():
    result = plan([0, 0, 0], [0, 0, 0.02], 0.03, PAPER_LIMITS)
    assert result.frame.b == 0.0 and result.frame.lam == 0.0 and result.T > 0
    assert (result.k1, result.k2) == default_table()(0.0) and result.k_source == 'default'
    dense = result.evaluate(np.linspace(0, result.T, 2001))
    np.testing.assert_allclose(dense.position[:, :2], 0.0, atol=1e-15)
    assert 0.05 <= dense.position[:, 2].max() <= 0.05 + 0.05 * 0.03
    ends = result.evaluate(np.array([0.0, result.T]))  # at rest at both ends (Eq. 9)
    for name in ('velocity', 'acceleration', 'jerk'):
        assert np.max(np.abs(getattr(ends, name))) < 1e-9, name
    # the paper's table does not cover lambda = 0: refused, or optimized online
    with pytest.raises(DomainError) as error:
        plan([0, 0, 0], [0, 0, 0.02], 0.03, PAPER_LIMITS, table=paper_table())
    assert error.value.value == 0.0 and '[5, 42]' in str(error.value)
    optimized = plan([0, 0, 0], [0, 0, 0.02], 0.03, PAPER_LIMITS, table=paper_table(),
                     out_of_domain='optimize')
    assert optimized.k_source == 'optimized'
    assert optimized.k1 == pytest.approx(result.k1, abs=0.01)
    given = plan([0, 0, 0], [0, 0, 0.02], 0.03, PAPER_LIMITS, k=(0.3, 0.1))
    assert given.k_source == 'given'


def test_lambda_outside_the_table_is_a_domain_error_naming_the_range():
    with pytest.raises(DomainError) as error:
        plan([0, 0, 0], [1.0, 0, 0], 0.01, PAPER_LIMITS, table=paper_table())
    assert error.value.value == pytest.approx(100.0)
    assert '[5, 42]' in str(error.value)
    assert plan([0, 0, 0], [1.0, 0, 0], 0.01, PAPER_LIMITS).k_source == 'default'
    with pytest.raises(DomainError) as error:  # 2.5 m at 2 mm: lambda 1250
        plan([0, 0, 0], [2.5, 0, 0], 0.002, PAPER_LIMITS)
    assert '[0, 1000]' in str(error.value)
    result = plan([0, 0, 0], [2.5, 0, 0], 0.002, PAPER_LIMITS, out_of_domain='optimize')
    assert result.k_source == 'optimized'


def test_eta_other_than_the_tables_is_refused_unless_optimizing(eac):
    with pytest.raises(InvalidRequestError, match='eta'):
        plan(eac['start'], eac['goal'], eac['height'], PAPER_LIMITS, eta=0.3)


@pytest.mark.parametrize('kwargs, name', [
    ({'start': [math.nan, 0, 0]}, 'start.x'),
    ({'goal': [0.5, math.inf, 0]}, 'goal.y'),
    ({'start': [0, 0]}, 'start size'),
    ({'goal': 'abc'}, 'goal'),
    ({'height': 0.0}, 'height'),
    ({'height': -0.1}, 'height'),
    ({'height': math.nan}, 'height'),
    ({'eta': 0.0}, 'eta'),
    ({'eta': 1.0}, 'eta'),
    ({'eta': math.nan}, 'eta'),
    ({'period': 0.0}, 'period'),
    ({'k': (0.0, 0.1)}, 'k1'),
    ({'k': (0.3, 1.5)}, 'k2'),
    ({'T': 0.01}, 'T'),
    ({'method': 'spline'}, 'method'),
    ({'period': 1e-7}, 'samples (T / period)'),
])
def test_bad_input_is_a_typed_error_naming_value_and_range(eac, kwargs, name):
    request = {'start': eac['start'], 'goal': eac['goal'], 'height': eac['height'],
               'limits': PAPER_LIMITS, 'eta': 0.5}
    request.update(kwargs)
    with pytest.raises(InvalidRequestError) as error:
        plan(**request)
    assert error.value.name == name
    assert 'allowed range' in str(error.value)


@pytest.mark.parametrize('limits', [{'v_max': 0.0, 'a_max': 1.0}, {'v_max': 1.0, 'a_max': -2.0},
                                    {'v_max': math.nan, 'a_max': 1.0},
                                    {'v_max': 1.0, 'a_max': 1.0, 'j_max': 0.0}])
def test_non_positive_limits_are_rejected(limits):
    with pytest.raises(InvalidRequestError, match='limits'):
        CartesianLimits(**limits)


def test_errors_share_one_base_class():
    assert issubclass(DomainError, BsplinePnpError)
    assert issubclass(InvalidRequestError, ValueError)


LIMIT_SETS = (PAPER_LIMITS, CartesianLimits(3.0, 30.0, 500.0),
              CartesianLimits(2.0, 20.0, None, 3.0, 40.0),
              CartesianLimits(2.0, 20.0, 300.0, None, 5.0))


def test_the_one_call_plan_equals_its_parts_bit_for_bit():
    # An unshaped B-spline plan under Cartesian limits is timed and sampled in one compiled
    # call (profile_kernels.timed_move); every figure must be what the parts give.
    rng = np.random.default_rng(5)
    checked = 0
    for trial in range(120):
        start = rng.uniform(-0.4, 0.4, 3)
        goal = start + rng.uniform(-0.5, 0.5, 3)
        if trial % 11 == 0:
            goal[:2] = start[:2]  # vertical only
        yaw = rng.uniform(-3.0, 3.0, 2) if trial % 3 else (0.0, 0.0)
        limits = LIMIT_SETS[trial % 4]
        period = (1e-3, 4e-3, 0.0123)[trial % 3]
        height = rng.uniform(0.005, 0.1)
        result = plan((*start, yaw[0]), (*goal, yaw[1]), height, limits, period=period)
        profile, frame = result.profile, result.frame
        peaks, rms = profile.stats((frame.b, 1.0), (1, 2, 3))
        yaw_peaks = (0.0, 0.0)
        if result.yaw_change != 0.0 and (limits.yaw_rate_max or limits.yaw_acc_max):
            yaw_peaks = tuple(abs(result.yaw_change) * profile.peaks((1.0, 0.0), (1, 2)))
        timing = cycle_time(tuple(peaks), yaw_peaks, limits)
        assert (timing.T, timing.binding_limit, timing.bounds) == (
            result.T, result.binding_limit, result.timing.bounds)
        t = sample_times(result.T, period)
        assert np.array_equal(t, result.samples.t)
        again = result.evaluate(t)  # the general sampling
        for name in again.__dataclass_fields__:
            assert np.array_equal(getattr(again, name), getattr(result.samples, name)), name
        assert np.array_equal(frame.via_points(), result.via_points)
        assert np.array_equal(profile.via_times * result.T, result.via_times)
        length = frame.b if frame.b > 0.0 else frame.mean_rise
        assert compute_indices(profile, frame.b, length) == result.indices
        assert result.peaks == tuple(float(p / result.T ** r) for r, p in zip((1, 2, 3), peaks))
        given = plan((*start, yaw[0]), (*goal, yaw[1]), height, limits, period=period,
                     T=1.3 * result.T)
        assert given.binding_limit == 'given' and given.timing.bounds == result.timing.bounds
        with pytest.raises(InvalidRequestError, match=f'the {result.binding_limit} limit'):
            plan((*start, yaw[0]), (*goal, yaw[1]), height, limits, period=period,
                 T=0.9 * result.T)
        checked += 1
    assert checked == 120
