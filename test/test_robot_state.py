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

"""The robot state the planner may plan from: fresh, finite, inside the limits, at rest."""

import math

from bspline_pnp.common.errors import InvalidRequestError
from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros.robot_state import StateWatch
import numpy as np
import pytest

ROBOT = load_robot('delta')
NAMES = list(ROBOT.joint_names)
HOME = [float(v) for v in ROBOT.home]
SECOND = 10**9


def _watch(position=HOME, velocity=(0.0,) * 4, at=0):
    watch = StateWatch(ROBOT.limits)
    watch.update(NAMES, list(position), list(velocity), at)
    return watch


def test_a_fresh_state_at_rest_is_planned_from():
    watch = _watch()
    np.testing.assert_array_equal(watch.checked(SECOND // 10, 0.5, 0.02), HOME)
    assert StateWatch(ROBOT.limits).checked(0, 0.5, 0.02) is None  # none yet


def test_the_joints_are_taken_by_name_and_other_robots_are_counted():
    watch = _watch()
    watch.update(list(reversed(NAMES)), list(reversed(HOME)), [], SECOND)
    np.testing.assert_array_equal(watch.position, HOME)
    watch.update(['joint_1', 'joint_2'], [0.0, 0.0], [], SECOND)
    assert watch.ignored == 1 and watch.received_ns == SECOND


def test_a_stale_state_is_refused_with_its_age():
    watch = _watch(at=0)
    with pytest.raises(InvalidRequestError) as error:
        watch.checked(2 * SECOND, 0.5, 0.02)
    assert error.value.name == 'joint state age' and error.value.value == 2.0
    assert 'state_timeout' in error.value.allowed
    assert watch.checked(2 * SECOND, 0.0, 0.02) is not None  # 0: any age


@pytest.mark.parametrize('position, needle', [
    ([math.nan, *HOME[1:]], 'arm_1 position nan'),
    ([HOME[0] + 2 * math.pi, *HOME[1:]], 'outside its limits [-0.7, 1.4]'),
])
def test_a_non_finite_or_out_of_limit_state_is_refused(position, needle):
    # The campaign: NaN from the driver was skipped and the last good state used without a
    # word; arm_1 at home + 2 pi gave a plan from 0.5236 rad, a 2 pi step.
    watch = _watch(position)
    with pytest.raises(InvalidRequestError) as error:
        watch.checked(0, 0.5, 0.02)
    assert needle in str(error.value)
    watch.update(NAMES, HOME, [0.0] * 4, 1)  # a good state again: planned from
    assert watch.checked(1, 0.5, 0.02) is not None


def test_a_moving_robot_is_refused_unless_a_plan_of_ours_explains_it():
    watch = _watch(velocity=(0.5, 0.0, 0.0, 0.0))
    with pytest.raises(InvalidRequestError) as error:
        watch.checked(0, 0.5, 0.02)
    assert 'no plan of ours explains it' in str(error.value)
    assert error.value.name == 'arm_1 speed' and error.value.value == 0.5
    with pytest.raises(InvalidRequestError) as error:
        watch.checked(0, 0.5, 0.02, ours_until_ns=SECOND // 4)
    assert 'settling after the previous plan (for at most another 0.25 s)' in str(error.value)
    assert watch.checked(0, 0.5, 0.0) is not None  # 0: not checked
    assert _watch(velocity=()).checked(0, 0.5, 0.02) is not None  # no velocities given
