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


r"""Performance indices of a motion profile (the paper, Eqs. 18-19).

With the path normalized to b = 1 and T = 1 (Eq. 17), the indices are

.. math::
    a_{max} = \max_\tau \|\mathbf{a}(\tau)\|, \quad
    a_{rms} = \Big(\int_0^1 \|\mathbf{a}\|^2 d\tau\Big)^{1/2},

and likewise v_max, j_max and j_rms. A vertical-only move (b = 0) is normalized by
its mean rise instead, since b is zero.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Protocol

from bspline_pnp.common.records import maker
from bspline_pnp.motion.ppoly import PiecewisePolynomial
import numpy as np


class MotionProfile(Protocol):
    """What the planner, the optimizer and the simulator need of a profile.

    A profile gives, as functions of the normalized time tau in [0, 1], the
    normalized u coordinate s_u = u / b and the v coordinate [m].
    """

    name: str
    max_order: int

    @property
    def via_times(self) -> np.ndarray:
        """Return the normalized times of P1..P5, shape (5,)."""

    def sample(self, tau: np.ndarray, max_order: int) -> np.ndarray:
        """Evaluate derivatives 0..max_order at sorted tau, shape (N, max_order + 1, 2)."""

    def peaks(self, scale: tuple[float, float], orders: tuple[int, ...]) -> np.ndarray:
        """Return max over tau of ||(scale[0] s_u^(r), scale[1] v^(r))|| for r in orders."""

    def stats(self, scale: tuple[float, float], orders: tuple[int, ...]
              ) -> tuple[np.ndarray, np.ndarray]:
        """Return (peaks, rms) of the scaled derivative norms for r in orders."""


class PolynomialMotion:
    """Profile methods for a profile held as a piecewise polynomial ``curve``."""

    curve: PiecewisePolynomial

    def sample(self, tau: np.ndarray, max_order: int) -> np.ndarray:
        """Evaluate derivatives 0..max_order at sorted tau, shape (N, max_order + 1, 2)."""
        return self.curve.sample(tau, max_order)

    def peaks(self, scale: tuple[float, float], orders: tuple[int, ...]) -> np.ndarray:
        """Exact peaks of the scaled derivative norms (see PiecewisePolynomial.norm_peaks)."""
        return self.curve.norm_stats(orders, scale)[0]

    def stats(self, scale: tuple[float, float], orders: tuple[int, ...]
              ) -> tuple[np.ndarray, np.ndarray]:
        """(peaks, rms) of the scaled derivative norms, in one pass."""
        peaks, _, rms = self.curve.norm_stats(orders, scale)
        return peaks, rms


@dataclass(frozen=True)
class Indices:
    """Normalized performance indices (b = 1, T = 1) of Eqs. 18-19.

    Attributes:
        v_max: Peak speed.
        a_max: Peak acceleration.
        a_rms: RMS acceleration.
        j_max: Peak jerk.
        j_rms: RMS jerk.
    """

    v_max: float
    a_max: float
    a_rms: float
    j_max: float
    j_rms: float

    @classmethod
    def from_stats(cls, peaks, rms, length: float) -> 'Indices':
        """Normalize peaks and RMS of orders 1, 2, 3 (in metres per tau^r) by a length [m]."""
        return _make_indices(float(peaks[0] / length), float(peaks[1] / length),
                             float(rms[1] / length), float(peaks[2] / length),
                             float(rms[2] / length))

    def as_dict(self) -> dict[str, float]:
        """Return the indices by name."""
        return asdict(self)


_make_indices = maker(Indices)


def compute_indices(profile: MotionProfile, b: float, length: float) -> Indices:
    """Compute the indices of Eqs. 18-19 of a profile for a path of width b [m].

    Args:
        profile: The motion profile.
        b: Path width [m].
        length: Normalizing length [m]: b, or the mean rise when b = 0.
    """
    return Indices.from_stats(*profile.stats((b, 1.0), (1, 2, 3)), length)
