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

"""The robot's state as the planner may use it: fresh, finite, inside the limits, at rest.

``StateWatch`` keeps the latest ``joint_states`` of the robot (ROS-free: names, positions,
velocities and the receipt time) and says, for a plan, whether it can be planned from, or
why not, with the number: older than ``state_timeout`` (the driver stopped), a non-finite
value or a position outside the joint limits (a wrapped encoder), or a robot in motion
(a joint faster than ``still_velocity``) that no plan of ours explains. A message that
does not name every joint of the robot is another robot's, and only counted.
"""

from __future__ import annotations

from typing import Optional, Sequence

from bspline_pnp.common.errors import InvalidRequestError
from bspline_pnp.robots.model import JointLimits
import numpy as np

#: A position this far beyond a limit is still inside it (rounding of the driver) [rad, m].
LIMIT_SLACK = 1e-6


class StateWatch:
    """The latest joint state of one robot and the reasons it may not be planned from."""

    def __init__(self, limits: JointLimits):
        """Watch the joints of ``limits`` (in its joint order)."""
        self.limits = limits
        self.names = limits.names
        self.position: Optional[np.ndarray] = None
        self.velocity: Optional[np.ndarray] = None
        self.received_ns = 0
        self.problem: Optional[str] = None  # why the latest state cannot be used
        self.ignored = 0  # messages of other robots (not every joint named)

    def update(self, names: Sequence[str], position: Sequence[float],
               velocity: Sequence[float], now_ns: int) -> bool:
        """Take a JointState (its names, positions and velocities) received at ``now_ns``.

        Returns:
            Whether it is this robot's (else it is only counted in ``ignored``).
        """
        index = {name: k for k, name in enumerate(names)}
        if len(position) != len(names) or any(n not in index for n in self.names):
            self.ignored += 1
            return False
        q = np.array([position[index[n]] for n in self.names], dtype=float)
        qd = None
        if len(velocity) == len(names):
            qd = np.array([velocity[index[n]] for n in self.names], dtype=float)
        self.received_ns = now_ns
        self.problem = self._problem(q, qd)
        self.position, self.velocity = q, qd
        return True

    def _problem(self, q: np.ndarray, qd: Optional[np.ndarray]) -> Optional[str]:
        for name, value in zip(self.names, q):
            if not np.isfinite(value):
                return f'joint_states gives {name} position {value}'
        if qd is not None:
            for name, value in zip(self.names, qd):
                if not np.isfinite(value):
                    return f'joint_states gives {name} velocity {value}'
        found = self.limits.outside(q, LIMIT_SLACK)
        if found is None:
            return None
        joint, value = found
        low, high = joint.position
        return (f'joint_states puts {joint.name} at {value:.6g}, outside its limits '
                f'[{low:g}, {high:g}] (a wrapped or uncalibrated encoder?)')

    def age(self, now_ns: int) -> float:
        """Seconds since the latest state arrived (inf if none has)."""
        return (now_ns - self.received_ns) * 1e-9 if self.position is not None else np.inf

    def checked(self, now_ns: int, timeout: float, still: float,
                ours_until_ns: int = 0) -> Optional[np.ndarray]:
        """Return the latest positions if a plan may start from them; None if none arrived.

        Args:
            now_ns: The time now, on the clock of ``update``.
            timeout: Oldest usable state [s]; 0: any age.
            still: Fastest joint speed of a robot at rest; 0: not checked.
            ours_until_ns: Until when a trajectory of ours explains a motion (0: none).

        Raises:
            InvalidRequestError: The state is stale, invalid, or the robot is moving.
        """
        if self.position is None:
            return None
        age = self.age(now_ns)
        if timeout > 0.0 and age > timeout:
            raise InvalidRequestError(
                'joint state age', round(age, 3), f'[0, {timeout:g}] s (state_timeout)',
                'the latest joint_states is too old to plan from: has the robot driver '
                'stopped publishing?')
        if self.problem is not None:
            raise InvalidRequestError('joint state', self.problem,
                                      'finite positions inside the joint limits')
        if still > 0.0 and self.velocity is not None:
            fastest = int(np.argmax(np.abs(self.velocity)))
            speed = float(abs(self.velocity[fastest]))
            if speed > still:
                name = self.names[fastest]
                if now_ns < ours_until_ns:
                    raise InvalidRequestError(
                        f'{name} speed', round(speed, 6), f'[0, {still:g}] (still_velocity)',
                        'the robot is still settling after the previous plan (for at most '
                        f'another {(ours_until_ns - now_ns) * 1e-9:.3g} s); send the next '
                        'request during a move (it is queued) or once the robot is at rest')
                raise InvalidRequestError(
                    f'{name} speed', round(speed, 6), f'[0, {still:g}] (still_velocity)',
                    'the robot is moving and no plan of ours explains it: a plan from '
                    'rest would jump behind it')
        return self.position
