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

"""Moves back to back: the continuation holds exactly what executes, then the next move."""

from bspline_pnp.ros.schedule import Schedule, Segment
from bspline_pnp.simulation.closed_loop import Reference, sample_reference
import numpy as np
import pytest

NS = 10**9


def _segment(plan_id, q0, q1, duration=0.3, count=17):
    """Make a rest-to-rest move q0 -> q1 on uneven point times, with exact derivatives."""
    s = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(plan_id).random(count - 2)]))
    t = s * duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    curve = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    d = np.asarray(q1) - np.asarray(q0)
    return Segment(plan_id, 0.0, t, q0 + shape[:, None] * d, rate[:, None] * d,
                   curve[:, None] * d, np.tile([1.0, -2.0], (count, 1)) + shape[:, None])


def _consumer(t, q, qd, qdd):
    """Return what a consumer (the controller's quintic, as simulated) executes."""
    return Reference(('a', 'b'), np.asarray(t), np.asarray(q), np.asarray(qd),
                     np.asarray(qdd), None)


def _executed(schedule, times):
    """Sample the schedule as the consumer executes it, at `times` [s from the anchor]."""
    out = []
    for x in times:
        for segment in schedule.segments[::-1]:
            if x >= segment.begin:
                local = min(x - segment.begin, float(segment.t[-1]))
                reference = _consumer(segment.t, segment.position, segment.velocity,
                                      segment.acceleration)
                out.append(sample_reference(reference, np.array([local]))[0][0])
                break
    return np.array(out)


@pytest.mark.parametrize('dwell', [0.0, 0.05])
def test_the_continuation_coincides_with_what_executes(dwell):
    schedule = Schedule()
    schedule.restart(2 * NS, _segment(1, [0.0, 0.0], [1.0, -0.5]))
    schedule.append(_segment(2, [1.0, -0.5], [0.2, 0.4]), dwell)
    schedule.append(_segment(3, [0.2, 0.4], [0.0, 0.0]), dwell)
    everything = list(schedule.segments)
    now = 0.1234567
    points = schedule.points_from(2 * NS + int(now * NS))
    assert points.t[0] == 0.0 and np.all(np.diff(points.t) > 0.0)
    assert points.t[-1] == pytest.approx(schedule.segments[-1].end - now, abs=1e-12)
    taus = np.linspace(0.0, points.t[-1], 2001)
    continued = sample_reference(_consumer(points.t, points.position, points.velocity,
                                           points.acceleration), taus)[0]
    schedule.segments = everything
    assert np.max(np.abs(continued - _executed(schedule, now + taus))) < 1e-9


def test_a_continuation_in_a_dwell_holds_the_goal_and_one_before_the_start_waits():
    schedule = Schedule()
    first = _segment(1, [0.0, 0.0], [1.0, -0.5])
    schedule.restart(0, first)
    schedule.append(_segment(2, [1.0, -0.5], [0.0, 0.0]), 0.2)
    assert schedule.executing(int(0.4 * NS)) and not schedule.executing(int(0.81 * NS))
    points = schedule.points_from(int(0.35 * NS))  # in the dwell
    assert np.array_equal(points.position[0], first.position[-1])
    assert not points.velocity[0].any() and points.t[1] == pytest.approx(0.15)
    np.testing.assert_array_equal(schedule.goal(), [0.0, 0.0])
    assert schedule.last_plan() == 2
    later = Schedule()
    later.restart(NS, _segment(1, [0.0, 0.0], [1.0, -0.5]))  # starts in 1 s
    points = later.points_from(0)
    assert points.t[0] == pytest.approx(1.0)  # the consumer reaches it from its state


def _queued_pair():
    # a move from t = 0 and one queued right after it
    schedule = Schedule()
    first = _segment(1, [0.0, 0.0], [1.0, -0.5])
    schedule.restart(0, first)
    second = _segment(2, [1.0, -0.5], [0.0, 0.0])
    schedule.append(second, 0.0)
    return schedule, first, second


def test_a_queued_move_that_goes_out_after_its_start_starts_later_not_cut():
    schedule, first, second = _queued_pair()
    assert schedule.not_before(second, int(0.2 * NS)) == 0.0  # in time: unchanged
    assert schedule.begin_ns(second) == int(0.3 * NS)
    late = int(0.38 * NS)  # published 80 ms after the second move was to start
    assert schedule.not_before(second, late) == pytest.approx(0.08)
    assert schedule.begin_ns(second) == late
    points = schedule.points_from(late)
    np.testing.assert_array_equal(points.position[0], first.position[-1])  # where it waits
    assert not points.velocity[0].any() and not points.acceleration[0].any()
    np.testing.assert_allclose(points.position[1:], second.position[1:], atol=0)  # all of it
    np.testing.assert_allclose(points.t[1:], second.t[1:], atol=1e-12)


def test_a_queued_move_keeps_a_lead_for_its_delivery():
    # Fresh-clone CI: a queued move that went out after its start, started at once, was
    # begun part way by a consumer that took it in tens of milliseconds later (the robot
    # at rest left the path tolerance). With a lead it waits at the goal for that long.
    schedule, first, second = _queued_pair()
    assert schedule.not_before(second, int(0.2 * NS), 0.03) == 0.0  # 100 ms ahead: in time
    assert schedule.not_before(second, int(0.28 * NS), 0.03) == pytest.approx(0.01)
    published = int(0.38 * NS)  # 70 ms after its (shifted) start
    assert schedule.not_before(second, published, 0.03) == pytest.approx(0.1)
    assert schedule.begin_ns(second) == pytest.approx(published + 0.03 * NS, abs=1)
    points = schedule.points_from(published)
    np.testing.assert_array_equal(points.position[0], first.position[-1])  # waits at rest
    assert not points.velocity[0].any()
    np.testing.assert_allclose(points.t[1:], second.t + 0.03, atol=1e-9)  # all of it, later
    np.testing.assert_allclose(points.position[1:], second.position, atol=0)
