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


"""The plan facade: a pick-and-place request in, a frozen, sampled Cartesian plan out.

``plan`` strings the core together: the local frame (path), the look-up
lambda -> (k1*, k2*) (lookup, or the optimizer online), the profile (profile or a
baseline), the cycle time (timing), the indices (indices), and samples at a fixed
period in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools
import math
from typing import Optional, Sequence

from bspline_pnp.common.errors import DomainError, InvalidRequestError, require_finite, \
    require_open_unit, require_positive
from bspline_pnp.common.records import maker
from bspline_pnp.motion import profile_kernels as kernels
from bspline_pnp.motion.baselines import LameProfile, PiecewisePolyProfile
from bspline_pnp.motion.bspline_profile import BSplineProfile
from bspline_pnp.motion.indices import Indices, MotionProfile, PolynomialMotion
from bspline_pnp.motion.lookup import covers, default_table, LookupTable, NodeTable
from bspline_pnp.motion.path import checked_frame, LocalFrame, shortest_yaw_change, U_VIA
from bspline_pnp.motion.ppoly import readonly
from bspline_pnp.motion.shaping import Mode, shape_profile, ShapedProfile, shaper
from bspline_pnp.motion.timing import BOUND_NAMES, CartesianLimits, cycle_time, CycleTime, \
    MARGIN, need_slope, PAPER_LIMITS, shortest_feasible
import numpy as np


METHODS = ('bspline', 'piecewise', 'lame')
OUT_OF_DOMAIN = ('error', 'optimize')
#: Most samples one plan may hold (a 100 s move at 1 kHz).
MAX_SAMPLES = 100_000
#: Start and goal closer than this [m, rad] are the same pose (no motion).
SAME_POSE_TOLERANCE = 1e-12
#: Grid of the u-overshoot search of a profile that is not piecewise polynomial.
OVERSHOOT_GRID = 20_001
#: Most fixed-point steps of a shaped move's cycle time.
SHAPING_STEPS = 8
#: A shaped move's T is kept when its peaks would allow at most this much less.
SHAPING_TOLERANCE = 1e-3
#: Points of the shaped path compared with the unshaped one (path_deviation).
DEVIATION_GRID = 201


@dataclass(frozen=True)
class Samples:
    """Time samples of a plan in the base frame.

    Attributes:
        t: Times from the start of the move [s], strictly increasing, shape (N,).
        position: End-effector position [m], shape (N, 3).
        velocity: Velocity [m/s], shape (N, 3).
        acceleration: Acceleration [m/s^2], shape (N, 3).
        jerk: Jerk [m/s^3], shape (N, 3).
        yaw: Yaw about z [rad], shape (N,).
        yaw_rate: [rad/s], shape (N,).
        yaw_acceleration: [rad/s^2], shape (N,).
        yaw_jerk: [rad/s^3], shape (N,).
        phase: Progress along the u-profile (0 at the pick, 1 at the place) and its
            first three time derivatives [1, 1/s, 1/s^2, 1/s^3], shape (N, 4); the
            orientation of a 6-axis arm moves by this fraction.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_acceleration: np.ndarray
    yaw_jerk: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True)
class Plan:
    """A planned pick-and-place move; nothing in it can change after it is made.

    Attributes:
        method: 'bspline', 'piecewise' or 'lame'.
        frame: Local frame and via points of the path.
        lam: Width/height ratio lambda.
        eta: Lift-off ratio.
        k1: Time ratio factor k1 (nan for the baselines).
        k2: Time ratio factor k2 (nan for the baselines).
        k_source: Where k1, k2 came from: a table source, 'optimized', 'given' or 'none'.
        timing: Cycle time T, the limit that set it and every bound.
        indices: Normalized indices (b = 1, T = 1; mean rise instead of b if b = 0).
        peaks: Peak speed [m/s], acceleration [m/s^2] and jerk [m/s^3] of the move.
        yaw_start: Start yaw [rad].
        yaw_change: Yaw change, the shorter way round [rad].
        via_times: Times of P1..P5 [s], shape (5,).
        via_points: P1..P5 in the base frame [m], shape (5, 3).
        samples: The move sampled at the requested period, ending exactly at T.
        profile: The normalized motion profile, for evaluation at other times.
        shaping: The shapers the move was convolved with ('none', 'zv', 'zvd', 'ei', or
            two joined by '/' when the axes differ).
        shaper_delay: How much longer the shaping made the move [s].
    """

    method: str
    frame: LocalFrame
    lam: float
    eta: float
    k1: float
    k2: float
    k_source: str
    timing: CycleTime
    indices: Indices
    peaks: tuple[float, float, float]
    yaw_start: float
    yaw_change: float
    via_times: np.ndarray
    via_points: np.ndarray
    samples: Samples
    profile: Optional[MotionProfile] = field(repr=False, default=None)
    shaping: str = 'none'
    shaper_delay: float = 0.0

    @functools.cached_property
    def u_overshoot(self) -> float:
        """How far the tool moves backwards along u before the pick or beyond the place [m].

        The larger of the two; 0 for a move without width. The paper's via-point
        conditions put P2 and P4 at u = 0 and u = b with the tool still moving along u,
        so its profile dips below 0 and rises above b. Exact for polynomial profiles.
        """
        return 0.0 if self.profile is None else _u_overshoot(self.profile, self.frame)

    @functools.cached_property
    def path_deviation(self) -> float:
        """Largest distance of the shaped path from the unshaped one [m] (0 unshaped)."""
        base = getattr(self.profile, 'base', None)
        return 0.0 if base is None else _path_deviation(base, self.profile, self.frame)

    @property
    def T(self) -> float:  # noqa: N802 - the paper's symbol
        """Cycle time [s]."""
        return self.timing.T

    @property
    def binding_limit(self) -> str:
        """Name of the limit that set T."""
        return self.timing.binding_limit

    def evaluate(self, t: np.ndarray) -> Samples:
        """Evaluate the move at any sorted times t in [0, T] [s] (checks, dense re-sampling)."""
        t = np.asarray(t, dtype=float)
        if self.profile is None:
            return _rest_samples(t, self.frame.origin, self.yaw_start)
        return _sample(self.profile, self.frame, self.T, t, self.yaw_start, self.yaw_change)

    def summary(self) -> dict:
        """Scalar results with the JSON keys of the command-line tool, SI units."""
        out = {'method': self.method, 'lambda': self.lam, 'eta': self.eta, 'k1': self.k1,
               'k2': self.k2, 'k_source': self.k_source, 'T': self.T,
               'binding_limit': self.binding_limit,
               'bounds': dict(self.timing.bounds), 'b': self.frame.b,
               'gamma': self.frame.gamma, 'dz': self.frame.dz, 'height': self.frame.height,
               'peak_speed': self.peaks[0], 'peak_acceleration': self.peaks[1],
               'peak_jerk': self.peaks[2], 'yaw_change': self.yaw_change,
               'via_times': [float(x) for x in self.via_times],
               'via_points': [[float(x) for x in p] for p in self.via_points],
               'samples': int(self.samples.t.size), 'u_overshoot': self.u_overshoot,
               'shaping': self.shaping, 'shaper_delay': self.shaper_delay,
               'path_deviation': self.path_deviation}
        out.update(self.indices.as_dict())
        return out


_make_samples, _make_plan, _make_cycle_time = (maker(c) for c in (Samples, Plan, CycleTime))


def _pose(name: str, value: Sequence[float]) -> tuple[np.ndarray, float]:
    try:
        values = [float(v) for v in value]
    except (TypeError, ValueError):
        raise InvalidRequestError(name, value, 'x y z [yaw] as finite numbers') from None
    if len(values) not in (3, 4):
        raise InvalidRequestError(f'{name} size', len(values), '3 (x y z) or 4 (x y z yaw)')
    if not all(map(math.isfinite, values)):  # name the first that is not
        for label, number in zip(('x', 'y', 'z', 'yaw'), values):
            require_finite(f'{name}.{label}', number)
    return np.array(values[:3]), (values[3] if len(values) == 4 else 0.0)


@functools.lru_cache(maxsize=256)
def _polynomial_profile(method: str, k1: float, k2: float, v_via: tuple) -> MotionProfile:
    """Build the B-spline or Piecewise-poly profile of the v via values (kept and shared).

    A shaped plan builds the same profiles at every step of its timing.
    """
    if method == 'bspline':
        via = np.empty((5, 2))
        via[:, 0] = U_VIA
        via[:, 1] = v_via
        return BSplineProfile._build(k1, k2, via)
    return PiecewisePolyProfile.create(np.array(v_via))


@functools.lru_cache(maxsize=64)
def _online_optimum(lam: float, eta: float, w_a: float) -> tuple[float, float]:
    from bspline_pnp.motion.optimizer import optimize
    result = optimize(lam, eta, w_a)
    return result.k1, result.k2


def _factors(frame: LocalFrame, table: LookupTable | NodeTable, k: Optional[tuple[float, float]],
             out_of_domain: str, w_a: Optional[float]) -> tuple[float, float, str]:
    """(k1, k2, source) for the path, by the rules documented in ``plan``."""
    if k is not None:
        return k[0], k[1], 'given'
    weight = table.w_a if w_a is None else require_open_unit('w_a', w_a)
    if out_of_domain == 'optimize':
        in_table = (covers(table, frame.lam) and abs(frame.eta - table.eta) <= 1e-9
                    and abs(weight - table.w_a) <= 1e-9)
        if not in_table:
            return (*_online_optimum(round(frame.lam, 9), frame.eta, weight), 'optimized')
    if w_a is not None and abs(weight - table.w_a) > 1e-9:
        raise InvalidRequestError('w_a', weight, f'{table.w_a:g} (the table {table.source})')
    if frame.is_vertical and not covers(table, 0.0):
        move = ('a pure tool turn (start and goal at the same position)' if frame.dz == 0.0
                else 'a vertical-only move')
        raise DomainError(0.0, table.lambda_min, table.lambda_max, table.source, move)
    k1, k2 = table(frame.lam, frame.eta)
    return k1, k2, str(table.data.get('source', table.source)) if table.data else table.source


def _build_profile(method: str, frame: LocalFrame, k1: float, k2: float) -> MotionProfile:
    if method in ('bspline', 'piecewise'):
        return _polynomial_profile(method, k1, k2, tuple(frame.v_via.tolist()))
    if frame.dz != 0.0 or frame.is_vertical:
        raise InvalidRequestError('goal z - start z', frame.dz, '0 with b > 0 for the Lame curve',
                                  'the Lame baseline needs a symmetric path')
    return LameProfile.create(frame.b, frame.height, frame.eta)


def plan(start: Sequence[float], goal: Sequence[float], height: float,
         limits: Optional[CartesianLimits], eta: float = 0.5, period: float = 1e-3,
         method: str = 'bspline', table: Optional[LookupTable | NodeTable] = None,
         k: Optional[tuple[float, float]] = None, T: Optional[float] = None,  # noqa: N803
         out_of_domain: str = 'error', w_a: Optional[float] = None,
         shapers: Optional[tuple] = None) -> Plan:
    """Plan a pick-and-place move.

    Args:
        start: Pick pose (x, y, z[, yaw]) in the base frame [m, rad].
        goal: Place pose (x, y, z[, yaw]) in the base frame [m, rad].
        height: Clearance of the middle via point above the higher end [m], > 0.
        limits: Cartesian limits ([v], [a], optional [j] and yaw limits), or None
            when T is given and no Cartesian limit applies (joint-limit timing).
        eta: Lift-off / set-down ratio of Eq. 11, in (0, 1).
        period: Sample period [s], > 0.
        method: 'bspline' (the planner), or the paper's baselines 'piecewise', 'lame'.
        table: Look-up table for k1*, k2* (default: config/lut_default.yaml, lambda 0-1000).
        k: (k1, k2) to use instead of the look-up.
        T: Cycle time [s] to use instead of the limits; must not be shorter than theirs.
        out_of_domain: 'error' (default) refuses a lambda, eta or w_a the table does not
            cover; 'optimize' then solves Eqs. 20-22 online (about 0.1 s, cached).
        w_a: Weight of F_a for online optimization (default: the table's).
        shapers: (horizontal, vertical) ``shaping.Shaper`` to convolve the motion with
            (beyond the paper; see ``shaping``), or None. T is then the shaped move's,
            from its own exact peaks (the unshaped duration plus the shaper delay; with
            ``T`` given, that total), and the v profile is raised so that the shaped
            move keeps ``height`` above the higher end at mid-move.

    Returns:
        The frozen plan. Start equal to goal gives a no-motion plan: T = 0, a single
        sample at rest, binding limit 'none'. A vertical-only move (b = 0) lifts by
        ``height`` and comes down at the same x, y (lambda = 0, which the default
        table covers: its u axis stays at rest, its v axis is the same quintic spline).

    Raises:
        InvalidRequestError: Any value not finite or out of its range (the message
            names it and the range), including lambda outside the table (DomainError).
    """
    if method not in METHODS:
        raise InvalidRequestError('method', method, ', '.join(METHODS))
    if out_of_domain not in OUT_OF_DOMAIN:
        raise InvalidRequestError('out_of_domain', out_of_domain, ', '.join(OUT_OF_DOMAIN))
    if limits is None and T is None:
        raise InvalidRequestError('limits', None, 'a CartesianLimits, or None with T given')
    if limits is not None and not isinstance(limits, CartesianLimits):
        raise InvalidRequestError('limits', type(limits).__name__, 'a CartesianLimits')
    start_xyz, yaw_start = _pose('start', start)
    goal_xyz, yaw_goal = _pose('goal', goal)
    period = require_positive('period', period)
    if k is not None:
        k = (require_open_unit('k1', k[0]), require_open_unit('k2', k[1]))
    if T is not None:
        T = require_positive('T', T)
    frame = checked_frame(start_xyz, goal_xyz, require_positive('height', height),
                          require_open_unit('eta', eta))
    yaw_change = shortest_yaw_change(yaw_start, yaw_goal)
    table = default_table() if table is None else table
    if (frame.b <= 2.0 * SAME_POSE_TOLERANCE and abs(frame.dz) <= SAME_POSE_TOLERANCE
            and abs(yaw_change) <= SAME_POSE_TOLERANCE  # (b > 2 tol: a coordinate > tol)
            and max(abs(g - s) for g, s in zip(goal_xyz.tolist(), start_xyz.tolist()))
            <= SAME_POSE_TOLERANCE):
        return _no_motion(frame, yaw_start)
    if method == 'bspline':
        k1, k2, k_source = _factors(frame, table, k, out_of_domain, w_a)
    else:
        k1, k2, k_source = math.nan, math.nan, 'none'
    profile = _build_profile(method, frame, k1, k2)
    shaped = shapers is not None and max(s.delay for s in shapers) > 0.0
    if not shaped and limits is not None and type(profile) is BSplineProfile:
        timed = _timed(frame, k1, k2, k_source, profile, limits, T, period, yaw_start,
                       yaw_change)
        if timed is not None:
            return timed
    if shaped and T is not None:
        timing = peaks_tau = rms_tau = None  # the shaped move's own follow
    else:
        peaks_tau, rms_tau = profile.stats((frame.b, 1.0), (1, 2, 3))
        yaw_peaks = (0.0, 0.0)
        if yaw_change != 0.0 and limits is not None and (limits.yaw_rate_max
                                                         or limits.yaw_acc_max):
            yaw_peaks = tuple(abs(yaw_change) * profile.peaks((1.0, 0.0), (1, 2)))
        if limits is None:
            timing = CycleTime(T, 'given', {})
        else:
            timing = cycle_time(tuple(peaks_tau), yaw_peaks, limits)
    shaping = 'none'
    if shaped:
        profile, timing, peaks_tau, rms_tau = _shaped(
            profile, frame, method, k1, k2, shapers, limits, T, yaw_change, timing)
        shaping = '/'.join(dict.fromkeys(s.kind for s in shapers if s.delay > 0.0))
    elif T is not None and limits is not None:
        if T < timing.T / (1.0 + 1e-9):
            raise InvalidRequestError('T', T, f'[{timing.T:.6g}, inf) s',
                                      f'the {timing.binding_limit} limit needs at least that')
        timing = CycleTime(T, 'given', timing.bounds)
    return _assemble(method, frame, k1, k2, k_source, timing, profile, peaks_tau, rms_tau,
                     yaw_start, yaw_change, period, shaping)


def _assemble(method: str, frame: LocalFrame, k1: float, k2: float, k_source: str,
              timing: CycleTime, profile: MotionProfile, peaks_tau, rms_tau,
              yaw_start: float, yaw_change: float, period: float, shaping: str) -> Plan:
    """Sample the timed profile and freeze the plan."""
    duration = timing.T
    t = sample_times(duration, period)
    samples = _sample(profile, frame, duration, t, yaw_start, yaw_change, copy=False)
    length = frame.b if frame.b > 0.0 else frame.mean_rise
    indices = Indices.from_stats(peaks_tau, rms_tau, length)
    peaks = tuple(float(p / duration ** r) for r, p in zip((1, 2, 3), peaks_tau))
    return Plan(method, frame, frame.lam, frame.eta, k1, k2, k_source, timing, indices, peaks,
                yaw_start, yaw_change, readonly(profile.via_times * duration),
                readonly(_via_points(profile, frame)), samples, profile,
                shaping, getattr(profile, 'delay', 0.0))


def _timed(frame: LocalFrame, k1: float, k2: float, k_source: str, profile: BSplineProfile,
           limits: CartesianLimits, T: Optional[float], period: float,  # noqa: N803
           yaw_start: float, yaw_change: float) -> Optional[Plan]:
    """Plan the usual move (an unshaped B-spline under Cartesian limits) in one compiled call.

    ``profile_kernels.timed_move`` does what ``cycle_time``, ``sample_times``, ``_sample``
    and ``_via_points`` do for the other plans, in their arithmetic (the tests compare
    them); None for no motion, which the general path handles.
    """
    curve = profile.curve
    status, duration, binding, buffer = kernels.timed_move(
        curve.breaks, curve.coeffs, frame.b, frame.gamma, frame.origin, U_VIA, frame.v_via,
        profile.via_times, limits.values, math.nan if T is None else T, period, MAX_SAMPLES,
        yaw_start, yaw_change, MARGIN)
    if status == kernels.NO_MOTION:
        return None
    if status == kernels.SHORT_T:
        raise InvalidRequestError('T', T, f'[{duration:.6g}, inf) s',
                                  f'the {BOUND_NAMES[binding]} limit needs at least that')
    if status == kernels.TOO_MANY_SAMPLES:
        raise InvalidRequestError('samples (T / period)', int(duration), f'[1, {MAX_SAMPLES}]',
                                  'increase the period')
    buffer.setflags(write=False)  # the views below inherit it
    n = (buffer.size - kernels.TAIL) // kernels.PER_SAMPLE
    tail = kernels.PER_SAMPLE * n
    position, velocity, acceleration, jerk = buffer[n:13 * n].reshape(4, n, 3)
    yaw, yaw_rate, yaw_acceleration, yaw_jerk = buffer[13 * n:17 * n].reshape(4, n)
    v, a, j, _, _, _, rms_v, rms_a, rms_j, *values = buffer[tail + 20:].tolist()
    timing = _make_cycle_time(duration, 'given' if binding < 0 else BOUND_NAMES[binding],
                              {name: values[i] for i, name in limits.bounded})
    length = frame.b if frame.b > 0.0 else frame.mean_rise
    samples = _make_samples(buffer[:n], position, velocity, acceleration, jerk, yaw, yaw_rate,
                            yaw_acceleration, yaw_jerk, buffer[17 * n:tail].reshape(n, 4))
    return _make_plan('bspline', frame, frame.lam, frame.eta, k1, k2, k_source, timing,
                      Indices.from_stats((v, a, j), (rms_v, rms_a, rms_j), length),
                      (v / duration, a / duration ** 2, j / duration ** 3), yaw_start,
                      yaw_change, buffer[tail + 15:tail + 20],
                      buffer[tail:tail + 15].reshape(5, 3), samples, profile, 'none', 0.0)


def retime(result: Plan, T: float, limits: Optional[CartesianLimits],  # noqa: N803
           period: float = 1e-3) -> Plan:
    """Build the same move for another duration T [s] (as ``plan`` with T would).

    For the steps of a timing search: the path, k1, k2 and the shapers are the plan's,
    only the shaping is redone for T; an unshaped B-spline move under Cartesian limits is
    timed and sampled again (no look-up, no new frame). ``limits`` as in ``plan``.

    Raises:
        InvalidRequestError: A plan neither shaped nor such a B-spline move, or a T the
            limits do not allow.
    """
    profile = result.profile
    T = require_positive('T', T)  # noqa: N806
    if type(profile) is BSplineProfile and limits is not None:
        timed = _timed(result.frame, result.k1, result.k2, result.k_source, profile, limits, T,
                       require_positive('period', period), result.yaw_start, result.yaw_change)
        if timed is not None:
            return timed
    if not isinstance(profile, ShapedProfile):
        raise InvalidRequestError('plan', result.shaping, 'a shaped plan')
    shaped, timing, peaks_tau, rms_tau = _shaped(
        profile.base, result.frame, result.method, result.k1, result.k2, profile.shapers,
        limits, T, result.yaw_change, None)
    return _assemble(result.method, result.frame, result.k1, result.k2, result.k_source,
                     timing, shaped, peaks_tau, rms_tau, result.yaw_start, result.yaw_change,
                     require_positive('period', period), result.shaping)


def _shaped(profile: MotionProfile, frame: LocalFrame, method: str, k1: float, k2: float,
            shapers: tuple, limits: Optional[CartesianLimits], T: Optional[float],  # noqa: N803
            yaw_change: float, unshaped: CycleTime):
    """Shape the profile and time it by the shaped move's own exact peaks.

    The shaped move's shape depends on T (the impulse times are absolute), so T is the
    fixed point of "the shortest total duration its peaks allow", found from the unshaped
    T in a few steps; the shortest feasible one found is kept.

    Returns:
        (shaped profile, cycle time, peaks and RMS of the normalized derivatives).
    """
    if not isinstance(profile, PolynomialMotion):
        raise InvalidRequestError('shaping', method, "the 'bspline' or 'piecewise' method")
    unit = _polynomial_profile(method, k1, k2, (0.0, frame.eta, 1.0, frame.eta, 0.0))
    delay = max(s.delay for s in shapers)
    clearance = float(frame.v_via[2])
    scale = (frame.b, 1.0)

    def timed(duration: float):
        shaped = shape_profile(profile, unit, shapers, duration, clearance)
        peaks_tau, rms_tau = shaped.stats(scale, (1, 2, 3))
        if limits is None:
            return shaped, peaks_tau, rms_tau, None
        yaw_peaks = (0.0, 0.0)
        if yaw_change != 0.0 and (limits.yaw_rate_max or limits.yaw_acc_max):
            yaw_peaks = tuple(abs(yaw_change) * shaped.peaks((1.0, 0.0), (1, 2)))
        return shaped, peaks_tau, rms_tau, cycle_time(tuple(peaks_tau), yaw_peaks, limits)

    if T is not None:
        if not T > delay:
            raise InvalidRequestError('T', T, f'({delay:.6g}, inf) s',
                                      'longer than the shaper delay')
        shaped, peaks_tau, rms_tau, need = timed(T - delay)
        if need is not None and T < need.T / (1.0 + 1e-9):
            raise InvalidRequestError('T', T, f'[{need.T:.6g}, inf) s',
                                      f'the {need.binding_limit} limit needs at least that')
        return shaped, CycleTime(T, 'given', need.bounds if need else {}), peaks_tau, rms_tau

    trials = []

    def evaluate(total: float):
        built = timed(total - delay)
        trials.append((total, built[3].T))
        return built[3].T, built

    found = shortest_feasible(evaluate, unshaped.T + 0.5 * delay, SHAPING_TOLERANCE,
                              SHAPING_STEPS)
    if found is None:
        raise InvalidRequestError('shaping', ', '.join(s.kind for s in shapers),
                                  'a shaper whose move meets the limits',
                                  f'no feasible cycle time found in {SHAPING_STEPS} steps')
    total, (shaped, peaks_tau, rms_tau, need) = found
    shaped = replace(shaped, growth=need_slope(trials, total))
    return shaped, CycleTime(total, need.binding_limit, need.bounds), peaks_tau, rms_tau


def _path_deviation(unshaped: MotionProfile, shaped: MotionProfile, frame: LocalFrame,
                    count: int = DEVIATION_GRID) -> float:
    """Largest distance [m] of the shaped path from the unshaped one (in the u-v plane).

    Each of ``count`` points of the shaped path is compared with the unshaped path's
    polyline of 4 ``count`` points (nearest segment); geometric, so the time the shaped
    move takes along the path does not count.
    """
    tau = np.linspace(0.0, 1.0, count)
    a = unshaped.sample(np.linspace(0.0, 1.0, 4 * count), 0)[:, 0, :] * (frame.b, 1.0)
    p = shaped.sample(tau, 0)[:, 0, :] * (frame.b, 1.0)
    start, segment = a[:-1], np.diff(a, axis=0)
    length = np.maximum(np.sum(segment * segment, axis=1), 1e-30)
    worst = 0.0
    for chunk in np.array_split(np.arange(count), max(1, count // 64)):
        rel = p[chunk, None, :] - start[None]
        s = np.clip(np.sum(rel * segment[None], axis=2) / length[None], 0.0, 1.0)
        gap = rel - s[..., None] * segment[None]
        worst = max(worst, float(np.sqrt(np.min(np.sum(gap * gap, axis=2), axis=1)).max()))
    return worst


def _u_overshoot(profile: MotionProfile, frame: LocalFrame) -> float:
    """Backward travel along u before 0 or beyond b [m] (exact for polynomial profiles)."""
    if frame.b == 0.0:
        return 0.0
    if isinstance(profile, PolynomialMotion):
        low, high = profile.curve.channel_range(0)
    else:
        s_u = profile.sample(np.linspace(0.0, 1.0, OVERSHOOT_GRID), 0)[:, 0, 0]
        low, high = float(s_u.min()), float(s_u.max())
    return frame.b * max(0.0, -low, high - 1.0)


def sample_times(duration: float, period: float) -> np.ndarray:
    """Return the times 0, period, 2 period, ... and exactly ``duration`` last [s], fresh.

    Raises:
        InvalidRequestError: More than MAX_SAMPLES samples.
    """
    count = int(math.floor(duration / period + 1e-9)) + 1
    if count + 1 > MAX_SAMPLES:
        raise InvalidRequestError('samples (T / period)', count + 1, f'[1, {MAX_SAMPLES}]',
                                  'increase the period')
    extra = duration - (count - 1) * period > 1e-9 * max(period, duration)
    t = np.arange(count + extra, dtype=float)
    t *= period
    t[-1] = duration
    return t


def _via_points(profile: MotionProfile, frame: LocalFrame) -> np.ndarray:
    if isinstance(profile, BSplineProfile):
        return frame.via_points()  # the spline passes its via points exactly
    local = profile.sample(np.asarray(profile.via_times), 0)[:, 0]
    return frame.to_base(local)


def sample_axes(frame: LocalFrame) -> np.ndarray:
    """Return the base-frame images of the unit s_u and v (2, 3) that ``sample_move`` takes."""
    b, gamma = frame.b, frame.gamma  # b times ``frame.u_axis``, without its array
    return np.array(((b * math.cos(gamma), b * math.sin(gamma), 0.0), (0.0, 0.0, 1.0)))


def _sample(profile: MotionProfile, frame: LocalFrame, duration: float, t: np.ndarray,
            yaw_start: float, yaw_change: float, copy: bool = True) -> Samples:
    """Sample at times t; copy=False takes t over (a fresh float array of the caller's)."""
    t = np.array(t, dtype=float) if copy else t
    if isinstance(profile, PolynomialMotion):
        axes = sample_axes(frame)
        cartesian, yaw = np.empty((4, t.size, 3)), np.empty((4, t.size))
        phase = np.empty((t.size, 4))
        kernels.sample_move(profile.curve.breaks, profile.curve.coeffs, t, duration, axes,
                            frame.origin, yaw_start, yaw_change, cartesian, yaw, phase)
    else:
        tau = np.clip(t / duration, 0.0, 1.0)
        local = profile.sample(tau, 3) * (duration ** -np.arange(4.0))[None, :, None]
        cartesian = np.moveaxis(frame.to_base(local, derivative=True), 1, 0).copy()
        cartesian[0] += frame.origin
        yaw = (yaw_change * local[:, :, 0]).T.copy()
        yaw[0] += yaw_start
        phase = np.ascontiguousarray(local[:, :, 0])
    for array in (t, cartesian, yaw, phase):
        array.setflags(write=False)  # the views below inherit it
    return _make_samples(t, *cartesian, *yaw, phase)


def _rest_samples(t: np.ndarray, origin: np.ndarray, yaw: float) -> Samples:
    n = t.size
    zeros3, zeros = np.zeros((n, 3)), np.zeros(n)
    return Samples(readonly(np.array(t, dtype=float)), readonly(np.tile(origin, (n, 1))),
                   readonly(zeros3), readonly(zeros3.copy()), readonly(zeros3.copy()),
                   readonly(np.full(n, yaw)), readonly(zeros), readonly(zeros.copy()),
                   readonly(zeros.copy()), readonly(np.zeros((n, 4))))


def _no_motion(frame: LocalFrame, yaw: float) -> Plan:
    zero = Indices(0.0, 0.0, 0.0, 0.0, 0.0)
    return Plan('none', frame, frame.lam, frame.eta, math.nan, math.nan, 'none',
                CycleTime(0.0, 'none', {}), zero, (0.0, 0.0, 0.0), yaw, 0.0,
                readonly(np.zeros(5)), readonly(np.tile(frame.origin, (5, 1))),
                _rest_samples(np.zeros(1), frame.origin, yaw), None)


def warm_up() -> None:
    """Compile (or load from numba's cache) every planning kernel for the argument types in use.

    Runs the public paths once (a B-spline and a Piecewise-poly plan, curve sampling and
    peaks), so that no request pays for compilation; called at installation and by the
    planner node before it offers its service.
    """
    shapers = (shaper('zvd', Mode('horizontal', 20.0, 0.03)),
               shaper('zvd', Mode('vertical', 30.0, 0.03)))
    for method in ('bspline', 'piecewise'):
        plan((0.0, 0.0, 0.0), (0.7, 0.0, 0.0), 0.025, PAPER_LIMITS, method=method,
             shapers=shapers)
        result = plan((0.0, 0.0, 0.0), (0.7, 0.0, 0.0), 0.025, PAPER_LIMITS, method=method)
        curve = result.profile.curve
        curve.sample(np.linspace(0.0, 1.0, 3), 3)
        curve.norm_stats((1, 2, 3))
        curve.channel_range(0)
    via = np.array([[0.0, 0.0], [0.0, 0.01], [0.5, 0.02], [1.0, 0.01], [1.0, 0.0]])
    kernels.spline_coeffs(0.3, 0.1, via, np.empty(7), np.empty((6, 6, 2)))
