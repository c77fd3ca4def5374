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


r"""The peers, on the same path and limits: TOPP-RA (time-optimal) and Ruckig (jerk-limited).

Every method ends as a :class:`Move`, a Cartesian trajectory sampled at a fixed period, so
that one set of figures of merit (``figures``) and one simulator run apply to all:

* ``bspline``, ``piecewise``, ``lame``: ``planner.plan`` (the paper's T, or a given T);
* ``toppra``: the geometric path of our B-spline (the curve through the same five via
  points), parametrized by arc length, re-timed time-optimally by TOPP-RA under the
  same limits. TOPP-RA takes linear constraints only, so the norm limits are written
  exactly as TOPP-RA's second-order constraint w = (a_u, a_v, |v|^2): |v|^2 <= [v]^2 is
  linear in x = s-dot^2, and |a| <= [a] becomes the inscribed regular polygon of
  ``POLYGON`` sides (a_u cos t + a_v sin t <= [a] cos(pi / POLYGON)), which keeps |a| at
  most [a] and gives up at most 0.5 % of it. With a duration, TOPP-RA's specific-duration
  variant (TOPPRAsd) is used.
* ``ruckig``: the community Ruckig has no intermediate waypoints, so the move is a chain
  of four state-to-state segments P1 -> P2 -> P3 -> P4 -> P5 in the local (u, v) plane,
  each ending at the via point with the velocity and acceleration our B-spline has there
  at the same T. Ruckig limits each axis, so [v], [a] and [j] apply per axis and the
  norm of a diagonal motion can reach sqrt(2) times them (the figures show the norm).
  Without a duration the jerk limit is our B-spline's peak jerk at its T; with a
  duration every segment gets our segment's duration as its minimum duration and the
  jerk limit is the smallest (bisection) at which every segment still fits in it.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

from bspline_pnp.motion.planner import Plan, plan, sample_times, Samples
from bspline_pnp.motion.timing import CartesianLimits
import numpy as np
import ruckig
import toppra
import toppra.algorithm
import toppra.constraint

#: Sides of the polygon that writes |a| <= [a] as linear constraints for TOPP-RA.
POLYGON = 32
METHODS = ('bspline', 'piecewise', 'lame', 'toppra', 'ruckig')
#: Dense points of the B-spline curve behind TOPP-RA's arc-length path.
PATH_POINTS = 1001


class PeerError(RuntimeError):
    """A peer library failed on a move (its own status is in the message)."""


@dataclass(frozen=True)
class Move:
    """A Cartesian move of any method, sampled at a fixed period from rest to rest.

    Attributes:
        method: Name of the method.
        T: Duration [s].
        t: Times [s], shape (N,), from 0 to T.
        position: [m], shape (N, 3); velocity, acceleration and jerk likewise.
        origin: Pick point [m], shape (3,).
        u_axis: Unit horizontal direction of the move, shape (3,).
        b: Width of the move [m] (the u-progress is (position - origin) . u_axis / b).
    """

    method: str
    T: float
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    origin: np.ndarray
    u_axis: np.ndarray
    b: float

    def samples(self) -> Samples:
        """Return the move as a plan's ``Samples`` (yaw held at 0), for the robot models."""
        n = self.t.size
        zeros = np.zeros(n)
        phase = np.zeros((n, 4))
        if self.b > 0.0:
            for r, values in enumerate((self.position - self.origin, self.velocity,
                                        self.acceleration, self.jerk)):
                phase[:, r] = values @ self.u_axis / self.b
        return Samples(self.t, self.position, self.velocity, self.acceleration, self.jerk,
                       zeros, zeros, zeros, zeros, phase)


def from_plan(result: Plan, name: Optional[str] = None) -> Move:
    """Wrap a ``planner`` plan as a Move."""
    frame = result.frame
    s = result.samples
    return Move(name or result.method, result.T, np.asarray(s.t), np.asarray(s.position),
                np.asarray(s.velocity), np.asarray(s.acceleration), np.asarray(s.jerk),
                np.asarray(frame.origin), frame.u_axis, frame.b)


def _local_to_move(name: str, reference: Plan, t: np.ndarray, local: np.ndarray) -> Move:
    """Map (N, 4, 2) local (u [m], v [m]) derivatives 0..3 into the base frame."""
    frame = reference.frame
    axis = frame.u_axis
    base = local[:, :, :1] * axis + local[:, :, 1:] * np.array([0.0, 0.0, 1.0])
    base[:, 0] += frame.origin
    return Move(name, float(t[-1]), t, base[:, 0], base[:, 1], base[:, 2], base[:, 3],
                np.asarray(frame.origin), axis, frame.b)


def _local_curve(reference: Plan, tau: np.ndarray, order: int) -> np.ndarray:
    """Evaluate derivatives 0..order of our curve in metres along (u, v), (N, order + 1, 2)."""
    local = reference.profile.sample(tau, order).copy()
    local[:, :, 0] *= reference.frame.b
    return local


def toppra_path(reference: Plan):
    """Build TOPP-RA's geometric path: our curve in (u, v) [m] against arc length [m]."""
    tau = np.linspace(0.0, 1.0, PATH_POINTS)
    local = _local_curve(reference, tau, 1)
    speed = np.linalg.norm(local[:, 1], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(tau))])
    keep = np.concatenate([[True], np.diff(arc) > 1e-12 * arc[-1]])
    return toppra.SplineInterpolator(arc[keep], local[keep, 0])


def toppra_constraints(limits: CartesianLimits):
    """Write the norm limits [v], [a] as one TOPP-RA second-order constraint (module docs)."""
    angles = 2.0 * math.pi * np.arange(POLYGON) / POLYGON
    matrix = np.zeros((POLYGON + 1, 3))
    matrix[:POLYGON, 0], matrix[:POLYGON, 1] = np.cos(angles), np.sin(angles)
    matrix[POLYGON, 2] = 1.0
    bound = np.append(np.full(POLYGON, limits.a_max * math.cos(math.pi / POLYGON)),
                      limits.v_max ** 2)

    def inverse_dynamics(q, qd, qdd):
        return np.array([qdd[0], qdd[1], qd @ qd])

    return toppra.constraint.SecondOrderConstraint(
        inverse_dynamics, lambda q: matrix, lambda q: bound, dof=2,
        discretization_scheme=toppra.constraint.DiscretizationType.Interpolation)


def toppra_move(reference: Plan, limits: CartesianLimits, period: float,
                T: Optional[float] = None) -> Move:  # noqa: N803
    """Re-time our path with TOPP-RA: time-optimal, or lasting T [s] (TOPPRAsd).

    Raises:
        PeerError: TOPP-RA found no parametrization.
    """
    path = toppra_path(reference)
    constraint = toppra_constraints(limits)
    if T is None:
        algorithm = toppra.algorithm.TOPPRA([constraint], path, parametrizer='ParametrizeSpline')
    else:
        algorithm = toppra.algorithm.TOPPRAsd([constraint], path,
                                              parametrizer='ParametrizeSpline')
        algorithm.set_desired_duration(T)
    trajectory = algorithm.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise PeerError(f'TOPP-RA found no parametrization (T = {T})')
    duration = float(trajectory.duration)
    t = sample_times(duration, period)
    # The parametrization is a cubic spline in time (scipy); its jerk is piecewise constant.
    local = np.stack([trajectory.cspl(t, r) for r in range(4)], axis=1)
    return _local_to_move('toppra', reference, t, local)


def ruckig_segments(reference: Plan, limits: CartesianLimits, jerk: float,
                    T: Optional[float] = None) -> list:  # noqa: N803
    """Solve the four Ruckig segments; return their trajectories (module docs).

    Raises:
        PeerError: Ruckig refused a segment (its result code is in the message).
    """
    duration = reference.T if T is None else T
    tau = np.asarray(reference.via_times) / reference.T
    via = _local_curve(reference, tau, 2)
    via[:, 1] /= duration
    via[:, 2] /= duration ** 2
    generator = ruckig.Ruckig(2)
    segments = []
    for k in range(4):
        parameters = ruckig.InputParameter(2)
        parameters.current_position, parameters.target_position = via[k, 0], via[k + 1, 0]
        parameters.current_velocity, parameters.target_velocity = via[k, 1], via[k + 1, 1]
        parameters.current_acceleration = via[k, 2]
        parameters.target_acceleration = via[k + 1, 2]
        parameters.max_velocity = [limits.v_max] * 2
        parameters.max_acceleration = [limits.a_max] * 2
        parameters.max_jerk = [jerk] * 2
        if T is not None:
            parameters.minimum_duration = float((tau[k + 1] - tau[k]) * duration)
        trajectory = ruckig.Trajectory(2)
        result = generator.calculate(parameters, trajectory)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise PeerError(f'Ruckig segment P{k + 1} -> P{k + 2}: {result}')
        segments.append(trajectory)
    return segments


def ruckig_move(reference: Plan, limits: CartesianLimits, period: float,
                T: Optional[float] = None) -> Move:  # noqa: N803
    """Chain Ruckig through the via points: own timing, or fitted into T [s] (module docs)."""
    if T is None:
        segments = ruckig_segments(reference, limits, reference.peaks[2])
    else:
        segments = _fitted_segments(reference, limits, T)
    return _sample_segments(reference, segments, period)


def _fitted_segments(reference: Plan, limits: CartesianLimits, T: float) -> list:  # noqa: N803
    """Segments that last T with the smallest jerk limit that allows it (bisection)."""
    def fits(jerk):
        try:
            segments = ruckig_segments(reference, limits, jerk, T)
        except PeerError:
            return None
        total = sum(s.duration for s in segments)
        return segments if total <= T * (1.0 + 1e-9) else None

    high = reference.peaks[2] * (reference.T / T) ** 3
    while fits(high) is None:
        high *= 2.0
        if high > 1e9:
            raise PeerError(f'Ruckig cannot fit the via states into T = {T}')
    low = 0.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        if fits(middle) is None:
            low = middle
        else:
            high = middle
    return fits(high)


def _sample_segments(reference: Plan, segments: list, period: float) -> Move:
    ends = np.cumsum([0.0] + [s.duration for s in segments])
    t = sample_times(float(ends[-1]), period)
    local = np.empty((t.size, 4, 2))
    for i, time in enumerate(t):
        k = min(int(np.searchsorted(ends, time, side='right')) - 1, len(segments) - 1)
        within = min(max(time - ends[k], 0.0), segments[k].duration)
        position, velocity, acceleration = segments[k].at_time(within)
        local[i, 0], local[i, 1], local[i, 2] = position, velocity, acceleration
        local[i, 3] = [_profile_jerk(profile, within) for profile in segments[k].profiles[0]]
    return _local_to_move('ruckig', reference, t, local)


def _profile_jerk(profile, time: float) -> float:
    """Jerk of one axis' seven-phase Ruckig profile at a time in its segment."""
    ends = np.cumsum(profile.t)
    brake = float(profile.brake.duration) if profile.brake is not None else 0.0
    phase = int(np.searchsorted(ends, time - brake, side='right'))
    return float(profile.j[min(phase, 6)])


def figures(move: Move) -> dict:
    """Cycle time and the peaks and RMS of the move's norms [SI], from its samples."""
    t = move.t

    def rms(values):
        squared = np.sum(values ** 2, axis=1)
        return float(math.sqrt(np.trapezoid(squared, t) / move.T)) if move.T > 0 else 0.0

    return {'T': move.T,
            'v_max': float(np.max(np.linalg.norm(move.velocity, axis=1))),
            'a_max': float(np.max(np.linalg.norm(move.acceleration, axis=1))),
            'j_max': float(np.max(np.linalg.norm(move.jerk, axis=1))),
            'a_rms': rms(move.acceleration), 'j_rms': rms(move.jerk)}


def move_of(method: str, start, goal, height: float, limits: CartesianLimits, period: float,
            T: Optional[float] = None, **options) -> Move:  # noqa: N803
    """Plan a move by any method of ``METHODS`` on the same path and limits."""
    if method in ('bspline', 'piecewise', 'lame'):
        return from_plan(plan(start, goal, height, limits, period=period, method=method, T=T,
                              **options))
    reference = plan(start, goal, height, limits, period=period, **options)
    if method == 'toppra':
        return toppra_move(reference, limits, period, T)
    if method == 'ruckig':
        return ruckig_move(reference, limits, period, T)
    raise ValueError(f'method {method!r}; expected one of {", ".join(METHODS)}')
