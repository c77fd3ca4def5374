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

r"""Input shapers for the robot's lightly damped modes (beyond the paper).

A shaper is a train of impulses :math:`\sum_i A_i \delta(t - t_i)`, :math:`A_i > 0`,
:math:`\sum_i A_i = 1`. A motion convolved with it is a weighted sum of delayed copies of
itself: it keeps the motion's start and end (at rest in every derivative), its
continuity (C4 for the paper's quintic B-spline), and no derivative grows in magnitude
along one axis (a convex combination); it lasts longer by the last impulse time, the
shaper delay. The residual vibration of a mode :math:`(\omega, \zeta)` driven by the
shaped motion is that of the unshaped motion times the shaper's vibration ratio

.. math:: V(\omega, \zeta) = e^{-\zeta\omega t_n}\,\Big|\sum_i A_i\,
   e^{\zeta\omega t_i} e^{j\omega_d t_i}\Big|, \qquad \omega_d = \omega\sqrt{1-\zeta^2}.

Shapers (Singer and Seering 1990; Singhose, Seering and Singer 1994), with
:math:`K = e^{-\zeta\pi/\sqrt{1-\zeta^2}}` and the damped period :math:`T_d = 2\pi/\omega_d`:

* ``zv``: amplitudes (1, K) / (1 + K) at (0, T_d / 2): V = 0 at the mode;
* ``zvd``: (1, 2K, K^2) / (1 + K)^2 at (0, T_d / 2, T_d): V = 0 and dV/domega = 0;
* ``ei`` (extra insensitive, tolerance V_tol = 5 %): the undamped EI amplitudes
  ((1 + V_tol) / 4, (1 - V_tol) / 2, (1 + V_tol) / 4) at (0, T_d / 2, T_d), weighted by K
  per half period for the damping as the ZVD shaper is: V is about V_tol at the mode and
  stays below it over the widest band of the three (tests measure it).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Optional

from bspline_pnp.common.errors import InvalidRequestError
from bspline_pnp.motion import profile_kernels as kernels
from bspline_pnp.motion.indices import PolynomialMotion
from bspline_pnp.motion.ppoly import PiecewisePolynomial, readonly
import numpy as np

SHAPINGS = ('none', 'zv', 'zvd', 'ei')
AXES = ('horizontal', 'vertical')
#: Vibration tolerance of the extra-insensitive shaper at its design frequency.
EI_TOLERANCE = 0.05


@dataclass(frozen=True)
class Mode:
    """A lightly damped mode of the robot's end effector.

    Attributes:
        axis: 'horizontal' (along the move, the local u axis) or 'vertical' (v).
        frequency: Natural frequency [Hz].
        damping: Damping ratio, in [0, 1).
    """

    axis: str
    frequency: float
    damping: float

    def __post_init__(self):
        """Check the values (named errors with their ranges)."""
        if self.axis not in AXES:
            raise InvalidRequestError('mode axis', self.axis, str(list(AXES)))
        if not (math.isfinite(self.frequency) and self.frequency > 0.0):
            raise InvalidRequestError('mode frequency', self.frequency, '(0, inf) Hz')
        if not (math.isfinite(self.damping) and 0.0 <= self.damping < 1.0):
            raise InvalidRequestError('mode damping', self.damping, '[0, 1)')

    @property
    def damped_period(self) -> float:
        """T_d = 1 / (f sqrt(1 - zeta^2)) [s]."""
        return 1.0 / (self.frequency * math.sqrt(1.0 - self.damping ** 2))


@dataclass(frozen=True)
class Shaper:
    """An impulse train: amplitudes (sum 1, all positive) at times [s] from 0."""

    kind: str
    amplitudes: tuple
    times: tuple

    @property
    def delay(self) -> float:
        """Time of the last impulse [s]: how much longer a shaped motion lasts."""
        return float(self.times[-1])

    def vibration(self, frequency, damping: float) -> np.ndarray:
        """Residual vibration ratio V of modes at ``frequency`` [Hz] (array) and damping."""
        omega = 2.0 * math.pi * np.asarray(frequency, dtype=float)
        damped = omega * math.sqrt(1.0 - damping ** 2)
        times = np.asarray(self.times)
        weights = np.asarray(self.amplitudes) * np.exp(damping * omega[..., None] * (
            times - times[-1]))
        return np.abs(np.sum(weights * np.exp(1j * damped[..., None] * times), axis=-1))


IDENTITY = Shaper('none', (1.0,), (0.0,))


def shaper(kind: str, mode: Mode) -> Shaper:
    """Return the shaper ``kind`` ('none', 'zv', 'zvd', 'ei') designed for ``mode``."""
    if kind not in SHAPINGS:
        raise InvalidRequestError('shaping', kind, str(list(SHAPINGS)))
    if kind == 'none':
        return IDENTITY
    return _design(kind, mode.frequency, mode.damping)


@functools.lru_cache(maxsize=256)
def _design(kind: str, frequency: float, damping: float) -> Shaper:
    period = 1.0 / (frequency * math.sqrt(1.0 - damping ** 2))
    k = math.exp(-damping * math.pi / math.sqrt(1.0 - damping ** 2))
    if kind == 'zv':
        return Shaper(kind, (1.0 / (1.0 + k), k / (1.0 + k)), (0.0, 0.5 * period))
    times = (0.0, 0.5 * period, period)
    if kind == 'zvd':
        scale = (1.0 + k) ** 2
        return Shaper(kind, (1.0 / scale, 2.0 * k / scale, k * k / scale), times)
    # EI: the undamped amplitudes weighted by K per half period (see the module docs)
    raw = np.array([(1.0 + EI_TOLERANCE) / 4.0, (1.0 - EI_TOLERANCE) / 2.0 * k,
                    (1.0 + EI_TOLERANCE) / 4.0 * k * k])
    return Shaper(kind, tuple(float(a) for a in raw / raw.sum()), times)


def shape_curve(breaks: np.ndarray, coeffs: np.ndarray, shapers: tuple, duration: float
                ) -> tuple[np.ndarray, np.ndarray, float]:
    """Convolve a normalized piecewise-polynomial motion with one shaper per coordinate.

    Args:
        breaks: Normalized breaks (m + 1,) of the motion over [0, 1].
        coeffs: Local power coefficients (m, k + 1, d), lowest power first.
        shapers: One Shaper per coordinate (d).
        duration: The unshaped motion's duration [s].

    Returns:
        (breaks, coeffs, total): the shaped motion normalized over [0, 1] of its own
        duration ``total`` = duration + the largest shaper delay [s]; before and after
        each delayed copy its first and last values hold.
    """
    total = duration + max(s.delay for s in shapers)
    amplitudes, times, counts = _impulses(tuple(shapers))
    new_breaks, out = kernels.shape_columns(
        np.asarray(breaks, dtype=float), np.ascontiguousarray(coeffs, dtype=float),
        amplitudes, times / total, counts, duration / total)
    return new_breaks, out, total


@functools.lru_cache(maxsize=256)
def _impulses(shapers: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Amplitudes and times [s] (d, K) of one shaper per coordinate, and their counts (d,)."""
    width = max(len(s.times) for s in shapers)
    amplitudes, times = np.zeros((len(shapers), width)), np.zeros((len(shapers), width))
    for axis, shaper_ in enumerate(shapers):
        amplitudes[axis, :len(shaper_.times)] = shaper_.amplitudes
        times[axis, :len(shaper_.times)] = shaper_.times
    counts = np.array([len(s.times) for s in shapers], dtype=np.int64)
    return readonly(amplitudes), readonly(times), readonly(counts)


@dataclass(frozen=True)
class ShapedProfile(PolynomialMotion):
    """A motion profile convolved with one shaper per axis, over its own duration.

    Attributes:
        curve: Columns s_u and v [m], normalized over the shaped duration.
        shapers: (horizontal, vertical) shapers.
        duration: The unshaped motion's duration T0 [s]; the shaped one lasts
            T0 + ``delay``.
        delay: The shaper delay [s] (the larger of the two axes').
        lift: How much higher [m] the unshaped v profile was planned so that the shaped
            one keeps the clearance at mid-move.
        via: Normalized times of the unshaped via points, delayed by each axis' mean
            impulse time (where the shaped motion passes near them), shape (5,).
        base: The unshaped profile (for the path deviation).
        max_order: Highest derivative of the unshaped profile.
        growth: d need / d T of the Cartesian timing near the move's T, from the search
            that set it (nan if T was given): where a joint-limit search starts.
    """

    curve: PiecewisePolynomial
    shapers: tuple
    duration: float
    delay: float
    lift: float
    via: np.ndarray
    base: PolynomialMotion
    max_order: int = 5
    growth: float = math.nan
    name = 'shaped'

    @property
    def via_times(self) -> np.ndarray:
        """Normalized times of P1..P5 on the shaped motion (see ``via``)."""
        return self.via


def mean_delay(shaper_: Shaper) -> float:
    """Amplitude-weighted mean impulse time [s]: where a shaped motion's middle moves to."""
    return float(np.dot(shaper_.amplitudes, shaper_.times))


def shape_profile(base: PolynomialMotion, lift_unit: PolynomialMotion, shapers: tuple,
                  duration: float, clearance: float) -> ShapedProfile:
    """Shape a profile for (horizontal, vertical) shapers, keeping the mid-move clearance.

    Convolution averages v around its top, so the shaped v would pass below the clearance
    at mid-move. The v profile is linear in its via values, so adding ``x`` times the
    response ``lift_unit`` to the via values (0, eta, 1, eta, 0) raises it; ``x`` is
    solved so that the shaped v at mid-move (the unshaped middle plus the vertical
    shaper's mean delay) equals ``clearance`` exactly.

    Args:
        base: The unshaped profile (columns s_u and v), over [0, 1].
        lift_unit: A profile on the same breaks whose v column answers the unit lift.
        shapers: (horizontal, vertical) shapers.
        duration: The unshaped duration T0 [s].
        clearance: The v the shaped motion must reach at mid-move [m].
    """
    curve = base.curve
    coeffs = np.concatenate([curve.coeffs, lift_unit.curve.coeffs[:, :, 1:2]], axis=2)
    breaks, shaped, total = shape_curve(curve.breaks, coeffs,
                                        (shapers[0], shapers[1], shapers[1]), duration)
    middle = (0.5 * duration + mean_delay(shapers[1])) / total
    lift = kernels.lift_column(breaks, shaped, middle, clearance, 1, 2)
    out = shaped[:, :, :2].copy()
    via = np.empty(5)
    base_times = np.asarray(base.via_times) * duration
    via[:] = (base_times + mean_delay(shapers[0])) / total
    via[0], via[-1] = 0.0, 1.0
    return ShapedProfile(PiecewisePolynomial.from_arrays(breaks, out), tuple(shapers),
                         duration, total - duration, float(lift), readonly(via), base,
                         base.max_order)


def shapers_for(kind: str, modes: tuple) -> Optional[tuple]:
    """(horizontal, vertical) shapers of ``kind`` for the modes (an axis without one: none).

    Returns None for ``kind`` 'none'.

    Raises:
        InvalidRequestError: An unknown kind, or a shaping asked for without any mode.
    """
    if kind not in SHAPINGS:
        raise InvalidRequestError('shaping', kind, str(list(SHAPINGS)))
    if kind == 'none':
        return None
    if not modes:
        raise InvalidRequestError('shaping', kind, "'none' for a robot without modes",
                                  'add modes to the robot file (axis, frequency, damping)')
    by_axis = {mode.axis: mode for mode in modes}
    return tuple(shaper(kind, by_axis[axis]) if axis in by_axis else IDENTITY
                 for axis in AXES)
