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

"""Each published move followed to its outcome on joint_states (ROS-free).

As the joint_trajectory_controller checks its path and goal tolerances, ``Follower``
compares each joint state with the planned motion and decides, once per move:

- ``executed``: every joint within ``goal_tolerance`` of the goal (and, where the driver
  gives velocities, slower than the speed of a robot at rest) by T + ``goal_time``;
- ``aborted``: a joint left ``path_tolerance`` of the planned path during the move, or
  the goal was not reached by T + ``goal_time`` (which joint, when, by how much);
- ``not started``: by T + ``goal_time`` the robot never left the start;
- ``superseded``: a newer plan was published before this one was decided.

A move queued behind another (moves back to back, see ``ros.schedule``) is followed once
the one before it is decided; the one before it is ``executed`` when the robot comes
within ``goal_tolerance`` of its goal by the time the next has run ``LATENCY`` (at rest
or not: the next move is already commanded), else ``aborted``.

The plan starts when it is published (the controller starts on receipt); a state is
compared with the path over the last ``LATENCY`` seconds before it, so that the
delivery and the driver's own period do not count as path errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

#: A state is compared with the planned path over this window before its time [s]: the
#: delivery of the trajectory and of the state, and the driver's take-in (the simulator
#: takes 30-40 ms to take a trajectory in, a joint_trajectory_controller a cycle or two).
LATENCY = 0.1
EXECUTED, ABORTED, NOT_STARTED, SUPERSEDED = 'executed', 'aborted', 'not started', 'superseded'


@dataclass
class Move:
    """A published move: its id, when it started [ns], and its samples."""

    plan_id: int
    start_ns: int
    t: np.ndarray  # (N,) [s] from the start
    position: np.ndarray  # (N, n)
    start: str = ''
    goal: str = ''


@dataclass(frozen=True)
class Outcome:
    """How a move ended: one of the four outcomes, with the numbers that decided it."""

    plan_id: int
    outcome: str
    detail: str
    at: float  # [s] from the move's start
    joint: str = ''
    error: float = 0.0
    start: str = ''
    goal: str = ''


class Follower:
    """Follows one move at a time against the joint states, and those queued behind it."""

    def __init__(self, names: Sequence[str], path_tolerance: np.ndarray,
                 goal_tolerance: np.ndarray, goal_time: float, still: float):
        """Tolerances per joint [rad or m]; goal_time [s]; still: rest speed (0: none)."""
        self.names = tuple(names)
        self.path_tolerance = np.asarray(path_tolerance, dtype=float)
        self.goal_tolerance = np.asarray(goal_tolerance, dtype=float)
        self.goal_time = float(goal_time)
        self.still = float(still)
        self.moves: list[Move] = []  # the one followed, then those queued behind it
        self._left_start = False

    @property
    def move(self) -> Optional[Move]:
        """The move followed now (None: none)."""
        return self.moves[0] if self.moves else None

    def begin(self, move: Move, queued: bool = False) -> list[Outcome]:
        """Follow ``move``: after those followed (``queued``), or instead of them.

        Returns:
            The moves it supersedes (none if queued).
        """
        if queued and self.moves:
            self.moves.append(move)
            return []
        previous, self.moves, self._left_start = self.moves, [move], False
        return [Outcome(old.plan_id, SUPERSEDED, f'plan {move.plan_id} was published '
                        'before this one ended', (move.start_ns - old.start_ns) * 1e-9,
                        start=old.start, goal=old.goal) for old in previous]

    def updates(self, q: np.ndarray, qd: Optional[np.ndarray], now_ns: int) -> list[Outcome]:
        """Compare a joint state with the moves; return the outcomes it decides, in order."""
        out = []
        while self.moves:
            outcome = self.update(q, qd, now_ns)
            if outcome is None:
                break
            out.append(outcome)
        return out

    def update(self, q: np.ndarray, qd: Optional[np.ndarray], now_ns: int) -> Optional[Outcome]:
        """Compare a joint state with the move; return its outcome once decided."""
        move = self.move
        if move is None:
            return None
        t = (now_ns - move.start_ns) * 1e-9
        if t < 0.0:
            return None
        duration = float(move.t[-1])
        if np.any(np.abs(q - move.position[0]) > self.goal_tolerance):
            self._left_start = True
        if t <= duration:
            # the planned positions over [t - LATENCY, t]: its samples and both ends
            first = int(np.searchsorted(move.t, t - LATENCY))
            last = int(np.searchsorted(move.t, t, side='right'))
            span = np.vstack([move.position[first:last], self._at(max(t - LATENCY, 0.0)),
                              self._at(t)])
            error = np.maximum(span.min(axis=0) - q, q - span.max(axis=0))
            bad = error > self.path_tolerance
            if np.any(bad):
                j = int(np.argmax(np.where(bad, error - self.path_tolerance, -np.inf)))
                return self._end(ABORTED, f'{self.names[j]} left the path by {error[j]:.4g} '
                                 f'(path_tolerance {self.path_tolerance[j]:g}) at t = '
                                 f'{t:.4g} s', t, j, float(error[j]))
            return None
        gap = np.abs(q - move.position[-1])
        if len(self.moves) > 1:
            return self._handed_over(gap, t, duration)
        resting = qd is None or self.still <= 0.0 or bool(np.all(np.abs(qd) <= self.still))
        if np.all(gap <= self.goal_tolerance) and resting:
            return self._end(EXECUTED, f'at the goal {t - duration:.3g} s after T', t)
        if t > duration + self.goal_time:
            if not self._left_start and np.any(np.abs(move.position[-1] - move.position[0])
                                               > self.goal_tolerance):
                return self._end(NOT_STARTED, f'the robot never left the start by T + '
                                 f'goal_time ({duration + self.goal_time:.4g} s)', t)
            j = int(np.argmax(gap - self.goal_tolerance))
            reason = (f'{self.names[j]} is {gap[j]:.4g} from the goal (goal_tolerance '
                      f'{self.goal_tolerance[j]:g})' if gap[j] > self.goal_tolerance[j]
                      else 'the robot has not come to rest')
            return self._end(ABORTED, f'{reason} at T + goal_time ({t:.4g} s)', t, j,
                             float(gap[j]))
        return None

    def _handed_over(self, gap: np.ndarray, t: float, duration: float) -> Optional[Outcome]:
        """Decide a move that the next one follows: its goal reached as the next begins."""
        following = self.moves[1]
        if np.all(gap <= self.goal_tolerance):
            return self._end(EXECUTED, f'at the goal {t - duration:.3g} s after T; plan '
                             f'{following.plan_id} follows', t)
        begins = (following.start_ns - self.moves[0].start_ns) * 1e-9
        if t <= begins + LATENCY:
            return None
        j = int(np.argmax(gap - self.goal_tolerance))
        return self._end(ABORTED, f'{self.names[j]} is {gap[j]:.4g} from the goal '
                         f'(goal_tolerance {self.goal_tolerance[j]:g}) when plan '
                         f'{following.plan_id} had begun ({t:.4g} s)', t, j, float(gap[j]))

    def _at(self, t: float) -> np.ndarray:
        move = self.move
        return np.array([np.interp(t, move.t, move.position[:, j])
                         for j in range(move.position.shape[1])])

    def _end(self, outcome: str, detail: str, t: float, joint: int = -1,
             error: float = 0.0) -> Outcome:
        move = self.moves.pop(0)
        self._left_start = False
        return Outcome(move.plan_id, outcome, detail, t, self.names[joint] if joint >= 0
                       else '', error, move.start, move.goal)

    def expire(self, now_ns: int) -> Optional[Outcome]:
        """Decide a move for which no joint state came by T + goal_time (``not started``)."""
        move = self.move
        if move is None:
            return None
        t = (now_ns - move.start_ns) * 1e-9
        if t <= float(move.t[-1]) + self.goal_time + 1.0:
            return None
        return self._end(NOT_STARTED, 'no joint state came by T + goal_time (+1 s)', t)
