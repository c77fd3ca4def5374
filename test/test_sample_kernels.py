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

"""The compiled passes over joint samples give the NumPy forms' answers, bit for bit."""

from bspline_pnp.common.errors import BranchFlipError, JointLimitError
from bspline_pnp.robots import sample_kernels
from bspline_pnp.robots.model import BRANCH_MAX_STEP, BRANCH_RELATIVE, BRANCH_TOLERANCE, \
    check_branch, check_limits, JointLimit, JointLimits, JointSamples, QUANTITIES
import numpy as np
import pytest

frozen = sample_kernels.frozen


def _times(kind, count, rng):
    if kind == 'uniform':
        return np.arange(count) * 1e-3
    if kind == 'plan':  # a plan's grid: k period, then exactly T
        return np.append(np.arange(count - 1) * 1e-3, (count - 1.5) * 1e-3)
    return np.cumsum(rng.uniform(1e-4, 2e-3, count))


@pytest.mark.parametrize('kind', ['uniform', 'plan', 'uneven'])
@pytest.mark.parametrize('count', [3, 4, 229, 548])
def test_derivative_is_numpys_second_order_gradient(kind, count):
    rng = np.random.default_rng(count)
    t = _times(kind, count, rng)
    y = rng.standard_normal((count, 4))
    out = np.empty_like(y)
    sample_kernels.derivative(frozen(t), frozen(y), out)
    assert np.array_equal(out, np.gradient(y, t, axis=0, edge_order=2))


def _numpy_first_flip(t, q, qd, qdd):
    """Return (k, j) of the first miss by the NumPy form of model.check_branch, or None."""
    if float(np.max(np.diff(t))) > BRANCH_MAX_STEP:
        return None
    dt = np.diff(t)[:, None]
    step = dt * 0.5 * (qd[1:] + qd[:-1]) + dt * dt / 12.0 * (qdd[:-1] - qdd[1:])
    bad = np.argwhere(np.abs(np.diff(q, axis=0) - step) > BRANCH_TOLERANCE
                      + BRANCH_RELATIVE * np.abs(step))
    return tuple(int(i) for i in bad[0]) if bad.size else None


def test_first_flip_finds_the_pair_numpy_finds():
    rng = np.random.default_rng(7)
    checked = flips = 0
    for trial in range(300):
        count, n = int(rng.integers(2, 60)), int(rng.integers(1, 7))
        t = _times('uneven' if trial % 2 else 'plan', count, rng)
        if trial % 50 == 0:
            t[-1] = t[-2] + 2.0 * BRANCH_MAX_STEP  # too sparse: nothing is compared
        qd, qdd = rng.standard_normal((count, n)), rng.standard_normal((count, n))
        q = np.cumsum(np.vstack([np.zeros(n), 0.5 * np.diff(t)[:, None] * (qd[1:] + qd[:-1])]),
                      axis=0)
        if trial % 3 == 0:  # a jump of about the tolerance somewhere
            q[int(rng.integers(1, count)):, int(rng.integers(n))] += rng.uniform(0.5e-3, 2e-3)
        found = np.empty(2)
        index = sample_kernels.first_flip(frozen(t), frozen(q), frozen(qd), frozen(qdd),
                                          BRANCH_TOLERANCE, BRANCH_RELATIVE, BRANCH_MAX_STEP,
                                          found)
        expected = _numpy_first_flip(t, q, qd, qdd)
        assert (None if index < 0 else divmod(index, n)) == expected
        checked += 1
        flips += expected is not None
        if expected is not None:
            with pytest.raises(BranchFlipError):
                check_branch([f'j{i}' for i in range(n)], t, q, qd, qdd)
        else:
            check_branch([f'j{i}' for i in range(n)], t, q, qd, qdd)
    assert checked == 300 and 40 <= flips <= 150


def _samples(rng, count=40):
    scale = rng.uniform(0.8, 1.3)  # within every limit, or beyond some
    values = [rng.uniform(-scale, scale, (count, 2)) for _ in range(5)]
    return JointSamples(('a', 'b'), np.arange(count) * 1e-3, *values)


def test_the_compiled_limit_check_fails_exactly_where_the_numpy_form_does():
    limits = JointLimits((JointLimit('a', (-1.0, 1.0), 1.0, 1.0, None, 1.0),
                          JointLimit('b', (-1.1, 0.9), 1.1, 1.2, 1.15, 1.05)))
    rng = np.random.default_rng(3)
    outcomes = set()
    for trial in range(200):
        samples = _samples(rng)
        for quantity in QUANTITIES:
            values = getattr(samples, 'effort' if quantity == 'torque' else quantity)
            bound = limits.array(quantity)
            if quantity == 'position':
                beyond = np.any((values < bound[:, 0] - 1e-9 * np.abs(bound[:, 0]))
                                | (values > bound[:, 1] + 1e-9 * np.abs(bound[:, 1])))
            else:
                beyond = np.any(np.abs(values) / (bound * (1.0 + 1e-9)) - 1.0 > 0.0)
            try:
                check_limits(samples, limits, (quantity,))
                outcomes.add((quantity, False))
                assert not beyond
            except JointLimitError as error:
                outcomes.add((quantity, True))
                assert beyond and error.quantity == quantity
    assert len(outcomes) == 2 * len(QUANTITIES)  # every quantity passed and failed


def test_a_sample_on_its_limit_passes():
    limits = JointLimits((JointLimit('a', (-1.0, 1.0), 2.0, 3.0, 4.0, 5.0),))
    edge = np.array([[-1.0], [1.0]])
    samples = JointSamples(('a',), np.array([0.0, 1e-3]), edge, 2.0 * edge, 3.0 * edge,
                           4.0 * edge, 5.0 * edge)
    check_limits(samples, limits)
    with pytest.raises(JointLimitError):
        check_limits(samples, JointLimits((JointLimit('a', (-1.0, 1.0), 2.0, 3.0, 4.0,
                                                      5.0 * (1.0 - 1e-6)),)))


def test_unwrap_is_numpys():
    rng = np.random.default_rng(11)
    steps = np.array([np.pi, -np.pi, 2.0 * np.pi, -2.0 * np.pi, 0.1, 3.2, -3.2])
    for trial in range(600):
        count = int(rng.integers(1, 30))
        if trial % 3 == 0:  # steps of exactly pi and 2 pi, either way
            angles = np.cumsum(rng.choice(steps, count))
        elif trial % 3 == 1:  # atan2 outputs, as the Delta's yaw
            angles = np.arctan2(rng.uniform(-1.0, 1.0, count), rng.uniform(-1.0, 1.0, count))
        else:
            angles = rng.uniform(-10.0, 10.0, count)
        out = np.empty(count)
        sample_kernels.unwrap(frozen(angles), out)
        assert np.array_equal(out, np.unwrap(angles)), angles
