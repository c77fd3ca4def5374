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


r"""The pick-and-place path in its local frame (the paper, Eqs. 1, 2 and 11).

The local frame :math:`P_1\text{-}uv` has its origin at the pick point, its u axis
horizontal towards the place point (heading :math:`\gamma` about z, Eq. 1) and its
v axis along z. The five via points of Eq. 11 are

.. math:: P_1(0, 0),\ P_2(0, v_2),\ P_3(b/2, v_3),\ P_4(b, v_4),\ P_5(b, \Delta z).

The paper assumes pick and place at one height (:math:`\Delta z = 0`); here the two
may differ. ``height`` is the clearance h of the middle point above the higher end,
:math:`v_3 = \max(0, \Delta z) + h`; the lift-off and set-down points sit at the
fraction :math:`\eta` of the rise on their side, :math:`v_2 = \eta v_3`,
:math:`v_4 = \Delta z + \eta (v_3 - \Delta z)`. The width/height ratio of Eq. 2 uses
the mean rise, :math:`\lambda = b / (v_3 - \Delta z / 2)`, which is :math:`b / h` when
:math:`\Delta z = 0`. The u via points are :math:`(0, 0, 1/2, 1, 1)` times b, so the
normalized u profile does not depend on b.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from bspline_pnp.common.errors import InvalidRequestError, require_finite, require_open_unit, \
    require_positive
from bspline_pnp.common.records import maker
from bspline_pnp.motion.ppoly import readonly
import numpy as np


U_VIA = np.array([0.0, 0.0, 0.5, 1.0, 1.0])
U_VIA.setflags(write=False)

#: Horizontal distances below this [m] count as a vertical-only move (b = 0).
VERTICAL_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LocalFrame:
    """Local frame and via points of one pick-and-place path.

    Attributes:
        origin: Pick point P1 in the base frame [m], shape (3,).
        gamma: Heading of the u axis about z [rad] (Eq. 1); 0 for a vertical move.
        b: Horizontal width [m] (Eq. 2).
        dz: Place height minus pick height [m].
        height: Clearance h of P3 above the higher end point [m].
        eta: Lift-off / set-down ratio of Eq. 11, in (0, 1).
        lam: Width/height ratio b / (v3 - dz / 2) (Eq. 2 generalized).
        v_via: v coordinates of P1..P5 [m], shape (5,).
    """

    origin: np.ndarray
    gamma: float
    b: float
    dz: float
    height: float
    eta: float
    lam: float
    v_via: np.ndarray

    @property
    def mean_rise(self) -> float:
        """v3 - dz / 2 [m]: the height used in lambda."""
        return float(self.v_via[2] - 0.5 * self.dz)

    @property
    def is_vertical(self) -> bool:
        """True when the move has no horizontal width (b = 0)."""
        return self.b == 0.0

    @property
    def u_axis(self) -> np.ndarray:
        """Unit horizontal direction of the move in the base frame, shape (3,)."""
        return np.array([math.cos(self.gamma), math.sin(self.gamma), 0.0])

    def via_points(self) -> np.ndarray:
        """P1..P5 in the base frame [m], shape (5, 3)."""
        bx, by = self.b * math.cos(self.gamma), self.b * math.sin(self.gamma)
        x, y, z = self.origin.tolist()
        return np.array([[x + bx * u, y + by * u, z + v]
                         for u, v in zip(U_VIA.tolist(), self.v_via.tolist())])

    def to_base(self, local: np.ndarray, derivative: bool = False) -> np.ndarray:
        """Map local (s_u, v) to base-frame (x, y, z) by Eq. 1.

        Args:
            local: Normalized u (u / b) and v [m] in the last axis, shape (..., 2).
            derivative: True for derivatives (no translation by the origin).

        Returns:
            Base-frame coordinates [m] or their derivatives, shape (..., 3).
        """
        c, s = math.cos(self.gamma), math.sin(self.gamma)
        matrix = np.array([[self.b * c, self.b * s, 0.0], [0.0, 0.0, 1.0]])
        out = local @ matrix
        if not derivative:
            out = out + self.origin
        return out


_make_frame = maker(LocalFrame)


def local_frame(start: np.ndarray, goal: np.ndarray, height: float, eta: float) -> LocalFrame:
    """Build the local frame of a move from the pick point to the place point.

    Args:
        start: Pick point (x, y, z) in the base frame [m].
        goal: Place point (x, y, z) in the base frame [m].
        height: Clearance of the middle point above the higher end [m], > 0.
        eta: Lift-off / set-down ratio, in (0, 1).

    Raises:
        InvalidRequestError: A value is not finite, height <= 0, or eta outside (0, 1).
    """
    return checked_frame(_point('start', start), _point('goal', goal),
                         require_positive('height', height), require_open_unit('eta', eta))


def checked_frame(start: np.ndarray, goal: np.ndarray, height: float,
                  eta: float) -> LocalFrame:
    """Build the local frame of values already checked (see :func:`local_frame`).

    Args:
        start: Pick point, finite, a fresh float array of shape (3,) the frame keeps.
        goal: Place point, finite, shape (3,).
        height: Clearance, > 0.
        eta: Lift-off ratio, in (0, 1).
    """
    x0, y0, z0 = start.tolist()
    x1, y1, z1 = goal.tolist()
    b = math.hypot(x1 - x0, y1 - y0)
    if b < VERTICAL_TOLERANCE:
        b, gamma = 0.0, 0.0
    else:
        gamma = math.atan2(y1 - y0, x1 - x0)
    dz = z1 - z0
    v3 = max(0.0, dz) + height
    v_via = np.array([0.0, eta * v3, v3, dz + eta * (v3 - dz), dz])
    lam = b / (v3 - 0.5 * dz)
    return _make_frame(readonly(start), gamma, b, dz, height, eta, lam, readonly(v_via))


def shortest_yaw_change(yaw_start: float, yaw_goal: float) -> float:
    """Yaw change [rad] from start to goal the shorter way round, in [-pi, pi)."""
    yaw_start = require_finite('start yaw', yaw_start)
    yaw_goal = require_finite('goal yaw', yaw_goal)
    return (yaw_goal - yaw_start + math.pi) % (2.0 * math.pi) - math.pi


def _point(name: str, value) -> np.ndarray:
    try:
        point = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidRequestError(f'{name} position', value,
                                  '3 finite numbers (x, y, z)') from None
    if point.size != 3:
        raise InvalidRequestError(f'{name} position size', point.size, '3 (x, y, z)')
    if not math.isfinite(point.sum()):
        for axis, coordinate in zip('xyz', point):
            require_finite(f'{name}.{axis}', coordinate)
    return point
