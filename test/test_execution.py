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

"""A move followed to its outcome: executed, aborted, not started, superseded."""

from bspline_pnp.ros.execution import ABORTED, EXECUTED, Follower, Move, NOT_STARTED, \
    SUPERSEDED
import numpy as np
import pytest

NAMES = ('a', 'b')
T = 0.5
TIMES = np.linspace(0.0, T, 501)
# joint a moves 0 -> 1 (a quintic rest-to-rest), joint b stays
S = TIMES / T
PATH = np.column_stack([10 * S**3 - 15 * S**4 + 6 * S**5, np.zeros_like(S)])
NS = 10**9


def _follower():
    return Follower(NAMES, np.full(2, 0.05), np.full(2, 0.01), 0.5, 0.02)


def _run(follower, lag=0.0, stop_at=None, rate=100.0):
    """Feed joint states of a robot that follows the path `lag` s late (or stops)."""
    follower.begin(Move(7, 0, TIMES, PATH))
    for t in np.arange(0.0, T + 1.5, 1.0 / rate):
        follows = t - lag if stop_at is None else min(t - lag, stop_at)
        q = np.array([np.interp(follows, TIMES, PATH[:, j]) for j in range(2)])
        outcome = follower.update(q, np.zeros(2) if t > T + lag else None, int(t * NS))
        if outcome is not None:
            return outcome
    return follower.expire(int((T + 3.0) * NS))


def test_a_robot_that_follows_is_executed():
    outcome = _run(_follower(), lag=0.01)  # within the delivery allowance
    assert outcome.outcome == EXECUTED and outcome.plan_id == 7


def test_a_lagging_robot_is_aborted_with_the_joint_and_the_error():
    outcome = _run(_follower(), lag=0.15)
    assert outcome.outcome == ABORTED and outcome.joint == 'a' and outcome.error > 0.05
    assert 'left the path' in outcome.detail and outcome.at < T


def test_a_robot_that_stops_short_is_aborted_at_the_goal_time():
    follower = Follower(NAMES, np.full(2, 10.0), np.full(2, 0.01), 0.5, 0.02)
    outcome = _run(follower, stop_at=0.3)
    assert outcome.outcome == ABORTED and 'from the goal' in outcome.detail
    assert outcome.at > T + 0.5


def test_a_robot_that_never_moves_has_not_started():
    follower = _follower()
    follower.begin(Move(3, 0, TIMES, PATH))
    for t in np.arange(0.0, 2.0, 0.01):  # at the start all along: the path check would
        outcome = follower.update(PATH[0], None, int(t * NS))  # abort first
        if outcome is not None:
            break
    assert outcome.outcome == ABORTED  # it left the path tolerance at once
    lenient = Follower(NAMES, np.full(2, 10.0), np.full(2, 0.01), 0.5, 0.02)
    lenient.begin(Move(3, 0, TIMES, PATH))
    for t in np.arange(0.0, 2.0, 0.01):
        outcome = lenient.update(PATH[0], None, int(t * NS))
        if outcome is not None:
            break
    assert outcome.outcome == NOT_STARTED
    silent = _follower()
    silent.begin(Move(4, 0, TIMES, PATH))
    assert silent.expire(int(1.0 * NS)) is None
    assert silent.expire(int(3.0 * NS)).outcome == NOT_STARTED  # no state at all


def test_a_newer_plan_supersedes_the_one_under_way():
    follower = _follower()
    assert follower.begin(Move(1, 0, TIMES, PATH)) == []
    [outcome] = follower.begin(Move(2, int(0.2 * NS), TIMES, PATH))
    assert outcome.outcome == SUPERSEDED and outcome.plan_id == 1 and outcome.at == 0.2
    assert follower.move.plan_id == 2


BACK = PATH[::-1].copy()  # joint a 1 -> 0: the way back from the goal


def _back_to_back(follower, lag=0.0, stall=None, dwell=0.1, rate=1000.0):
    """Two moves queued back to back; the robot follows `lag` s late, or stalls at `stall`."""
    assert follower.begin(Move(1, 0, TIMES, PATH)) == []
    second = int((T + dwell) * NS)
    assert follower.begin(Move(2, second, TIMES, BACK), queued=True) == []
    times = np.concatenate([TIMES, second / NS + TIMES])
    path = np.concatenate([PATH, BACK])
    outcomes = []
    for t in np.arange(0.0, 2 * T + dwell + 1.5, 1.0 / rate):
        at = t - lag if stall is None else min(t - lag, stall)
        q = np.array([np.interp(at, times, path[:, j]) for j in range(2)])
        outcomes += follower.updates(q, np.zeros(2) if t > 2 * T + dwell + lag else None,
                                     int(t * NS))
    return outcomes


@pytest.mark.parametrize('dwell', [0.0, 0.1])
def test_moves_back_to_back_are_each_executed(dwell):
    first, second = _back_to_back(_follower(), lag=0.01, dwell=dwell)
    assert (first.plan_id, first.outcome) == (1, EXECUTED) and 'plan 2 follows' in first.detail
    assert (second.plan_id, second.outcome) == (2, EXECUTED)
    assert first.at == pytest.approx(T, abs=0.02)  # decided at its goal, not after a rest


def test_a_queued_move_is_not_superseded_and_a_stall_aborts_the_first():
    outcomes = _back_to_back(Follower(NAMES, np.full(2, 10.0), np.full(2, 0.01), 0.5, 0.02),
                             stall=0.3)
    assert [o.plan_id for o in outcomes][:1] == [1] and outcomes[0].outcome == ABORTED
    assert 'when plan 2 had begun' in outcomes[0].detail
    assert all(o.outcome != SUPERSEDED for o in outcomes)
