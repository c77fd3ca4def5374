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


"""Property tests over random requests (hypothesis, seeded, 2,000 examples each)."""

import math

from bspline_pnp.common.errors import BsplinePnpError
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import CartesianLimits
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np


SETTINGS = settings(max_examples=2000, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
coordinate = st.floats(-1.0, 1.0)
pose = st.tuples(coordinate, coordinate, st.floats(-1.0, -0.5), st.floats(-math.pi, math.pi))
factor = st.floats(0.02, 0.98)


@st.composite
def requests(draw):
    limits = CartesianLimits(v_max=draw(st.floats(0.1, 20.0)), a_max=draw(st.floats(1.0, 300.0)),
                             j_max=draw(st.one_of(st.none(), st.floats(100.0, 1e5))),
                             yaw_rate_max=draw(st.one_of(st.none(), st.floats(0.5, 30.0))))
    use_table = draw(st.booleans())
    return {'start': draw(pose), 'goal': draw(pose), 'height': draw(st.floats(0.005, 0.3)),
            'limits': limits, 'eta': 0.5 if use_table else draw(st.floats(0.05, 0.95)),
            'period': draw(st.sampled_from([1e-3, 2e-3, 4e-3])),
            'k': None if use_table else (draw(factor), draw(factor)),
            'method': draw(st.sampled_from(['bspline', 'bspline', 'piecewise']))}


def _peak(array):
    return float(np.max(np.linalg.norm(np.atleast_2d(array.T).T, axis=-1))) if array.size else 0.0


@SETTINGS
@given(requests())
def test_plans_are_finite_pass_via_points_and_respect_limits(request):
    try:
        result = plan(**request)
    except BsplinePnpError:
        return  # e.g. lambda outside the table: a typed refusal is a valid outcome
    samples = result.samples
    for array in (samples.t, samples.position, samples.velocity, samples.acceleration,
                  samples.jerk, samples.yaw, samples.yaw_rate):
        assert np.all(np.isfinite(array))
    assert np.all(np.diff(samples.t) > 0)
    if result.T == 0.0:
        return
    at_via = result.evaluate(result.via_times)
    np.testing.assert_allclose(at_via.position, result.via_points, atol=1e-9)
    np.testing.assert_allclose(samples.position[-1], request['goal'][:3], atol=1e-9)
    dense = result.evaluate(np.linspace(0.0, result.T, 4001))
    limits = request['limits']
    slack = 1.0 + 1e-9
    assert _peak(dense.velocity) <= limits.v_max * slack
    assert _peak(dense.acceleration) <= limits.a_max * slack
    if limits.j_max is not None:
        assert _peak(dense.jerk) <= limits.j_max * slack
    if limits.yaw_rate_max is not None:
        assert np.max(np.abs(dense.yaw_rate)) <= limits.yaw_rate_max * slack


bad_number = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0])


@SETTINGS
@given(requests(), st.sampled_from(['height', 'eta', 'period', 'x', 'k1']), bad_number)
def test_bad_values_raise_only_typed_errors(request, field, value):
    if field == 'x':
        request['start'] = (value,) + tuple(request['start'][1:])
    elif field == 'k1':
        request['k'] = (value, 0.5)
        request['method'] = 'bspline'
    else:
        request[field] = value
    try:
        plan(**request)
    except BsplinePnpError as error:
        assert 'allowed range' in str(error)
        return
    assert field == 'x' and math.isfinite(value)
