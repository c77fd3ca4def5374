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

"""Moves back to back: what the trajectory topic has queued, and how a new move joins it.

A joint_trajectory_controller replaces its trajectory when a new one arrives, and before
the new one's first point it interpolates from its own state (``Trajectory::sample`` in
ros2_controllers): a second, future-stamped message would cut the move under way. So a
move planned while another executes is published as one trajectory that holds the rest of
what executes (from the instant of publication, where the first point is what the
consumer's own interpolation gives there), the ``dwell`` at the goal, and the new move.
Its prefix coincides with what executes: the replacement is seamless.

``Schedule`` keeps the published points of each queued move (ROS-free): times from an
anchor [ns] (the start of the first move), positions, velocities, accelerations and
efforts, exactly as they went out, so that the continuation interpolates them as the
consumer does (quintic between points, effort linear).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from bspline_pnp.robots.thinning import quintic
import numpy as np

#: Points closer than this after the first point of a continuation are left out: the
#: first point is the consumer's own interpolation there, and the next one follows [s].
CLOSEST = 1e-4


@dataclass
class Segment:
    """One published move: its plan id, its start from the anchor [s] and its points."""

    plan_id: int
    begin: float
    t: np.ndarray  # (N,) [s] from the move's start
    position: np.ndarray  # (N, n)
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray

    @property
    def end(self) -> float:
        """Return when the move ends, from the anchor [s]."""
        return self.begin + float(self.t[-1])


@dataclass(frozen=True)
class Points:
    """Trajectory points: times (K,) [s] from the message's time 0 and (K, n) arrays."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray


class Schedule:
    """The moves published on the trajectory topic that have not ended yet."""

    def __init__(self):
        """Start empty: nothing executes."""
        self.anchor_ns = 0
        self.segments: list[Segment] = []

    def end_ns(self) -> int:
        """Return when the last move ends [ns] (0 if none was published)."""
        if not self.segments:
            return 0
        return self.anchor_ns + int(round(self.segments[-1].end * 1e9))

    def executing(self, now_ns: int) -> bool:
        """Whether a move of ours is still executing at ``now_ns``."""
        return bool(self.segments) and now_ns < self.end_ns()

    def goal(self) -> np.ndarray:
        """Return the joint positions at the end of the last move."""
        return self.segments[-1].position[-1]

    def last_plan(self) -> int:
        """Return the plan id of the last move."""
        return self.segments[-1].plan_id

    def restart(self, anchor_ns: int, segment: Segment) -> None:
        """Begin anew with ``segment`` at ``anchor_ns`` (its ``begin`` is set to 0)."""
        segment.begin = 0.0
        self.anchor_ns = anchor_ns
        self.segments = [segment]

    def append(self, segment: Segment, dwell: float) -> None:
        """Queue ``segment`` ``dwell`` seconds after the last move ends."""
        segment.begin = self.segments[-1].end + dwell
        self.segments.append(segment)

    def not_before(self, segment: Segment, now_ns: int, lead: float = 0.0) -> float:
        """Start ``segment``, and what follows it, no earlier than ``lead`` after ``now_ns``.

        A queued move whose trajectory goes out after its planned start (a busy machine
        held the publication up) would otherwise be cut: the consumer would begin it part
        way, away from where the robot waits. The robot is then at rest at the previous
        goal, so the move starts later instead, ``lead`` [s] after its publication so that
        its delivery and take-in do not cut it either. Returns the delay [s] (0 if in time).
        """
        late = (now_ns - self.begin_ns(segment)) * 1e-9 + lead
        if late <= 0.0:
            return 0.0
        for later in self.segments[self.segments.index(segment):]:
            later.begin += late
        return late

    def begin_ns(self, segment: Segment) -> int:
        """Return when ``segment`` starts [ns]."""
        return self.anchor_ns + int(round(segment.begin * 1e9))

    def points_from(self, now_ns: int) -> Points:
        """Return the points of everything still to execute, with times from ``now_ns``.

        The first point is the state the consumer's interpolation gives at ``now_ns``
        (at rest in a dwell); should nothing have started yet, the first move's first point
        comes later than time 0 and the consumer reaches it from its own state.
        """
        x = (now_ns - self.anchor_ns) * 1e-9
        first = self._state_at(x)
        self.segments = [s for s in self.segments if s.end > x] or self.segments[-1:]
        rows = []
        if first is not None:
            rows.append((0.0, *first))
        last = 0.0 if first is not None else -np.inf
        for segment in self.segments:
            times = segment.begin + segment.t - x
            for k in np.nonzero(times > last + CLOSEST)[0]:
                rows.append((float(times[k]), segment.position[k], segment.velocity[k],
                             segment.acceleration[k], segment.effort[k]))
            last = max(last, float(times[-1]))
        t, q, qd, qdd, tau = (np.array(column) for column in zip(*rows))
        return Points(t, q, qd, qdd, tau)

    def _state_at(self, x: float) -> Optional[tuple]:
        """Return (q, qd, qdd, effort) at ``x`` [s from the anchor], as the consumer has it."""
        previous = None
        for segment in self.segments:
            local = x - segment.begin
            if local < 0.0:
                if previous is None:
                    return None  # not started: the consumer goes to the first point
                break  # in the dwell before this move
            if local <= float(segment.t[-1]):
                return _interpolated(segment, local)
            previous = segment
        held = previous if previous is not None else self.segments[-1]
        zero = np.zeros_like(held.position[-1])
        return held.position[-1], zero, zero, held.effort[-1]


def _interpolated(segment: Segment, local: float) -> tuple:
    t = segment.t
    i = int(np.clip(np.searchsorted(t, local, side='right') - 1, 0, len(t) - 2))
    at, t0, t1 = np.array([local]), t[i:i + 1], t[i + 1:i + 2]
    p, v, a = segment.position, segment.velocity, segment.acceleration
    q, qd, qdd = quintic(at, t0, t1, p[i:i + 1], v[i:i + 1], a[i:i + 1], p[i + 1:i + 2],
                         v[i + 1:i + 2], a[i + 1:i + 2])
    weight = (local - t[i]) / (t[i + 1] - t[i])
    effort = (1.0 - weight) * segment.effort[i] + weight * segment.effort[i + 1]
    return q[0], qd[0], qdd[0], effort
