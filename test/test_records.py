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

"""The makers of frozen records make what the constructors make."""

import dataclasses

from bspline_pnp.common.records import maker, replaced
from bspline_pnp.motion import planner
from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
import pytest


def _fields(record):
    return [getattr(record, f.name) for f in dataclasses.fields(record)]


def test_a_made_plan_and_its_parts_equal_the_constructed_ones():
    # the compiled path: every record by its maker
    made = planner.plan((0.0, 0.0, 0.0), (0.7, 0.1, -0.02, 0.3), 0.025, PAPER_LIMITS)
    for record in (made, made.samples, made.frame, made.timing, made.indices):
        built = type(record)(*_fields(record))
        assert built == record and list(vars(built)) == list(vars(record))
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.__setattr__(dataclasses.fields(record)[0].name, None)
    assert dataclasses.replace(made, shaping='zv').shaping == 'zv'


def test_a_maker_takes_every_field_and_refuses_a_post_init():
    make, bounds = maker(planner.CycleTime), {'velocity': 1.0}
    assert make(1.0, 'velocity', bounds) == planner.CycleTime(1.0, 'velocity', bounds)
    with pytest.raises(TypeError):
        make(1.0, 'velocity')
    with pytest.raises(TypeError, match='__post_init__'):
        maker(CartesianLimits)


def test_a_replaced_record_equals_what_dataclasses_replace_makes():
    result = planner.plan((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), 0.05, PAPER_LIMITS)
    timing = dataclasses.replace(result.timing, binding_limit='arm_1.velocity')
    fast, slow = replaced(result, timing=timing), dataclasses.replace(result, timing=timing)
    assert type(fast) is type(slow) and fast == slow and fast.timing is timing
    assert result.timing is not timing  # the original is untouched
    with pytest.raises(TypeError, match="no field 'tiling'"):
        replaced(result, tiling=timing)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.timing = None
