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

r"""Closed-loop simulation of a robot executing a joint trajectory, with residual vibration.

* **Controller and drive**: the trajectory is handed over at every control step of dt
  (1 ms by default: ros2_control's update rate, joint_states and the accelerometer are
  sampled at it); the drive closes its loop at every servo step of ``servo_period``
  (0.25 ms by default, a whole fraction of dt: servo drives on a 1 kHz EtherCAT cycle close
  their position loops at 4 kHz or faster, interpolating the setpoints). At each servo step
  the torque is the feed-forward (the trajectory's effort, or the robot's inverse dynamics
  of the reference, or none) plus PD on the joint error, clipped at the torque limits
  (clipping is counted and reported), and held constant over the servo step. Set
  ``servo_period`` = dt for a loop closed at the control rate (a torque-mode drive).
* **Plant**: the robot's forward dynamics, integrated by the classical fourth-order
  Runge-Kutta method at the servo period; for the Delta the compiled closed form of its
  Pinocchio model (``backend: compiled``) or Pinocchio itself (``backend: pinocchio``,
  about 100x slower).
* **Compliance** (one-way coupled): the end-effector hangs on the rigid tool point by a
  lightly damped mass-spring mode along u (horizontal, along the move) and along v
  (vertical), :math:`\ddot x + 2\zeta\omega\dot x + \omega^2 x = -a_p`, driven by the
  tool-point acceleration :math:`a_p` and integrated exactly for :math:`a_p` held over
  each servo step. The end-effector acceleration is :math:`a_p + \ddot x =
  -(2\zeta\omega \dot x + \omega^2 x)`; the largest magnitude over a window after the
  end of the move is the residual vibration, measured as the paper measured it (an
  accelerometer on the travelling plate).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import functools
import math
from typing import Optional, Sequence

from bspline_pnp.common.errors import InvalidRequestError, UnreachableError
from bspline_pnp.robots.integrator import rk4_step
from bspline_pnp.robots.model import Robot
from bspline_pnp.robots.thinning import quintic
import numpy as np
from scipy.linalg import expm


FEED_FORWARD = ('trajectory', 'inverse_dynamics', 'none')
BACKENDS = ('compiled', 'pinocchio')


#: End stops beyond the position limits, as a fraction of each joint's range.
HARD_STOP_MARGIN = 0.02


class TrajectoryRejected(InvalidRequestError):
    """A joint trajectory the simulator refuses; the simulation holds its state."""


@dataclass(frozen=True)
class Compliance:
    """The end-effector mode along u and v: natural frequencies [Hz] and damping ratios."""

    frequency_u: float = 20.0
    frequency_v: float = 30.0
    damping_u: float = 0.03
    damping_v: float = 0.03

    def discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per axis (u, v): transition Phi (2, 2, 2), input Gamma (2, 2) and output C (2, 2).

        State (x, x-dot); exact for an input held over each step.
        """
        phis, gammas, outputs = [], [], []
        for frequency, damping in ((self.frequency_u, self.damping_u),
                                   (self.frequency_v, self.damping_v)):
            omega = 2.0 * math.pi * frequency
            a = np.array([[0.0, 1.0], [-omega ** 2, -2.0 * damping * omega]])
            augmented = np.zeros((3, 3))
            augmented[:2, :2] = a
            augmented[:2, 2] = [0.0, -1.0]
            block = expm(augmented * dt)
            phis.append(block[:2, :2])
            gammas.append(block[:2, 2])
            outputs.append(np.array([-omega ** 2, -2.0 * damping * omega]))
        return np.array(phis), np.array(gammas), np.array(outputs)

    def respond(self, excitation: np.ndarray, dt: float,
                state: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
        """End-effector acceleration (N, 2) for tool-point accelerations (N, 2) along u, v.

        Returns the response and the final mode state (2 axes, 2), to continue from.
        """
        phis, gammas, outputs = _discrete(self, dt)
        state = np.zeros((2, 2)) if state is None else np.array(state, dtype=float)
        out = np.empty((len(excitation), 2))
        for axis in range(2):
            (p00, p01), (p10, p11) = phis[axis].tolist()
            g0, g1 = gammas[axis].tolist()
            c0, c1 = outputs[axis].tolist()
            x0, x1 = state[axis].tolist()
            column = []
            for value in excitation[:, axis].tolist():
                x0, x1 = p00 * x0 + p01 * x1 + g0 * value, p10 * x0 + p11 * x1 + g1 * value
                column.append(c0 * x0 + c1 * x1)
            out[:, axis] = column
            state[axis] = (x0, x1)
        return out, state


@functools.lru_cache(maxsize=64)
def _discrete(compliance: Compliance, dt: float):
    return compliance.discrete(dt)


@dataclass(frozen=True)
class SimulationSettings:
    """Controller, integration and evaluation settings.

    Attributes:
        dt: Control step [s]: the trajectory's sampling, joint_states and accelerometer.
        kp: Proportional gains per joint [N m/rad or N/m].
        kd: Derivative gains per joint [N m s/rad or N s/m].
        feed_forward: 'trajectory' (the trajectory's effort), 'inverse_dynamics' or 'none'.
        compliance: The end-effector mode.
        residual_window: Window after the end of the move for residual vibration [s].
        settle_threshold: End-effector acceleration below which the move has settled [m/s^2].
        start_tolerance: Largest joint distance of a trajectory's start from the current
            state [rad or m].
        backend: 'compiled' or 'pinocchio' (Delta only; serial chains always use Pinocchio).
        max_duration: Longest trajectory accepted [s].
        max_points: Most points a trajectory may have.
        servo_period: The drive's servo (and integration) step [s]; dt must be a whole
            multiple of it.
    """

    dt: float
    kp: tuple
    kd: tuple
    feed_forward: str = 'trajectory'
    compliance: Compliance = Compliance()
    residual_window: float = 2.0
    settle_threshold: float = 0.5
    start_tolerance: float = 0.01
    backend: str = 'compiled'
    max_duration: float = 60.0
    max_points: int = 100_000
    servo_period: float = 0.00025

    @property
    def substeps(self) -> int:
        """Servo steps per control step (raises InvalidRequestError if not a whole number)."""
        ratio = self.dt / self.servo_period if self.servo_period > 0.0 else math.inf
        count = round(ratio) if math.isfinite(ratio) else 0
        if count < 1 or abs(count * self.servo_period - self.dt) > 1e-9 * self.dt:
            raise InvalidRequestError('servo_period', self.servo_period,
                                      f'dt / N for a whole N >= 1 (dt = {self.dt:g} s)')
        return count


@dataclass(frozen=True)
class Reference:
    """A joint trajectory to execute: names (n,), times (M,) from its start, and (M, n) arrays."""

    names: tuple
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: Optional[np.ndarray]

    @classmethod
    def from_samples(cls, samples) -> 'Reference':
        """Build the reference of a plan's JointSamples."""
        return cls(tuple(samples.names), np.asarray(samples.t), np.asarray(samples.position),
                   np.asarray(samples.velocity), np.asarray(samples.acceleration),
                   np.asarray(samples.effort))

    @property
    def duration(self) -> float:
        """Time of the last point [s]."""
        return float(self.t[-1])


def sample_reference(reference: Reference, times: np.ndarray):
    """Sample q, qd, qdd and effort at times (K,) [s], holding the last point after the end.

    Positions are quintic Hermite interpolants of the points' positions, velocities and
    accelerations (so the reference is smooth even if the points are sparse); effort is
    interpolated linearly.
    """
    t = reference.t
    times = np.clip(np.asarray(times, dtype=float), t[0], t[-1])
    if len(t) == 1:
        count = len(times)
        effort = None if reference.effort is None else np.repeat(reference.effort, count, 0)
        return (np.repeat(reference.position, count, 0), np.zeros((count, len(reference.names))),
                np.zeros((count, len(reference.names))), effort)
    index = np.clip(np.searchsorted(t, times, side='right') - 1, 0, len(t) - 2)
    p, v, a = reference.position, reference.velocity, reference.acceleration
    q, dq, ddq = quintic(times, t[index], t[index + 1], p[index], v[index], a[index],
                         p[index + 1], v[index + 1], a[index + 1])
    effort = None
    if reference.effort is not None:
        weight = ((times - t[index]) / (t[index + 1] - t[index]))[:, None]
        effort = (1 - weight) * reference.effort[index] + weight * reference.effort[index + 1]
    return q, dq, ddq, effort


@dataclass(frozen=True)
class MoveRecord:
    """What happened during one executed move, sampled at every step (K steps).

    Attributes:
        t: Time of each sample from the start of the move [s] (end of each step).
        position, velocity: Simulated joint state, (K, n).
        torque: Applied torque during each step's last servo step (estimated motor
            torque), (K, n).
        feed_forward: Its feed-forward part, (K, n).
        reference: Reference position at the end of each step, (K, n).
        tool_acceleration: Rigid tool-point acceleration in the base frame, (K, 3).
        end_effector: End-effector acceleration along u and v, (K, 2) [m/s^2].
        saturated: Whether a torque was clipped during the step, (K,).
        duration: T of the trajectory [s].
        u_axis: The horizontal unit vector u of the move in the base frame, (3,).
        excitation: Tool-point acceleration along u and v at every servo step, (K S, 2).
        servo_period: The servo step [s].
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    feed_forward: np.ndarray
    reference: np.ndarray
    tool_acceleration: np.ndarray
    end_effector: np.ndarray
    saturated: np.ndarray
    duration: float
    u_axis: np.ndarray
    excitation: np.ndarray
    servo_period: float

    def respond(self, compliance: Compliance) -> np.ndarray:
        """End-effector acceleration (K, 2) along u and v of other modes, for the same run.

        The modes are one-way coupled: the run's tool-point acceleration drives them.
        """
        response, _ = compliance.respond(self.excitation, self.servo_period)
        return response[len(self.excitation) // len(self.t) - 1::len(self.excitation)
                        // len(self.t)]


def _largest(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0


def summarize(record: MoveRecord, names: Sequence[str], settings: SimulationSettings) -> dict:
    """Compute the per-move figures: torques, tracking error, residual vibration, settling.

    Keys: ``peak_torque``, ``rms_torque`` (per joint), ``tracking_error_max`` [rad or m]
    over the move, ``residual_u``, ``residual_v`` (largest |end-effector acceleration| in
    (T, T + window]) [m/s^2], ``settle_time`` (from the start of the move until the
    move has ended and the end-effector acceleration stays below the threshold for good:
    when the gripper can release, at least T; None if not within the window),
    ``saturated_steps``,
    ``feed_forward_error_max`` (largest |torque - feed-forward| during the move, N m).
    """
    moving = record.t <= record.duration + 1e-12
    after = ~moving
    torque = record.torque
    out = {
        'peak_torque': {n: float(np.max(np.abs(torque[:, j]))) for j, n in enumerate(names)},
        'rms_torque': {n: float(np.sqrt(np.mean(torque[moving, j] ** 2)))
                       for j, n in enumerate(names)},
        'tracking_error_max': _largest(record.position[moving] - record.reference[moving]),
        'feed_forward_error_max': _largest(torque[moving] - record.feed_forward[moving]),
        'residual_u': float(np.max(np.abs(record.end_effector[after, 0]))) if np.any(after)
        else 0.0,
        'residual_v': float(np.max(np.abs(record.end_effector[after, 1]))) if np.any(after)
        else 0.0,
        'saturated_steps': int(np.sum(record.saturated)),
        'T': record.duration,
        'window': float(record.t[-1] - record.duration),
    }
    magnitude = np.hypot(record.end_effector[:, 0], record.end_effector[:, 1])
    above = np.nonzero(magnitude >= settings.settle_threshold)[0]
    if not np.any(after):
        out['settle_time'] = None
    elif above.size and above[-1] == len(magnitude) - 1:
        out['settle_time'] = None
    else:  # from the start of the move: the time a gripper can release at
        settled = float(record.t[above[-1] + 1]) if above.size else 0.0
        out['settle_time'] = max(settled, record.duration)
    return out


class Simulator:
    """A robot under joint control, stepping at dt; holds still when it has nothing to do."""

    def __init__(self, robot: Robot, settings: SimulationSettings,
                 q0: Optional[np.ndarray] = None):
        """Start at rest at q0 (default: the robot's home pose)."""
        self.robot = robot
        self.q = np.array(robot.home if q0 is None else q0, dtype=float)
        self.qd = np.zeros(len(robot.joint_names))
        self._limits = robot.limits.array('torque')
        self.update(settings)

    def update(self, settings: SimulationSettings) -> None:
        """Check and use other settings from the next step on (the state is kept).

        Raises:
            InvalidRequestError: Gains not one per joint, an unknown feed-forward or backend.
        """
        n = len(self.robot.joint_names)
        for name in ('kp', 'kd'):
            gains = getattr(settings, name)
            if len(gains) != n:
                raise InvalidRequestError(f'{name} size', len(gains), f'{n} (one per joint)')
        if settings.feed_forward not in FEED_FORWARD:
            raise InvalidRequestError('feed_forward', settings.feed_forward, str(FEED_FORWARD))
        if settings.backend not in BACKENDS:
            raise InvalidRequestError('backend', settings.backend, str(BACKENDS))
        self._substeps = settings.substeps
        self.settings = settings
        self._kp = np.asarray(settings.kp, dtype=float)
        self._kd = np.asarray(settings.kd, dtype=float)
        compiled_form = hasattr(self.robot, 'kernel_parameters')
        self._compiled = settings.backend == 'compiled' and compiled_form

    def check(self, reference: Reference, limits: bool = True, start: bool = True) -> None:
        """Raise TrajectoryRejected for a trajectory this robot cannot start executing now.

        Unknown or missing joints, more points than ``max_points``, sizes that do not
        match, non-finite values, times that do not increase strictly or go beyond
        ``max_duration``, a point outside the robot's position or velocity limits, or
        (with ``start``) a first point further than the start tolerance from the current
        simulated state.
        """
        names = tuple(self.robot.joint_names)
        if len(reference.t) > self.settings.max_points:
            raise TrajectoryRejected('points', len(reference.t),
                                     f'[1, {self.settings.max_points}] (max_points)')
        if tuple(reference.names) != names:
            if set(reference.names) != set(names):
                raise TrajectoryRejected('joint_names', list(reference.names), str(list(names)))
            raise TrajectoryRejected('joint_names order', list(reference.names),
                                     str(list(names)))
        t = np.asarray(reference.t, dtype=float)
        if t.ndim != 1 or len(t) == 0:
            raise TrajectoryRejected('points', len(t), '[1, inf)')
        for name in ('position', 'velocity', 'acceleration', 'effort'):
            value = getattr(reference, name)
            if value is None and name == 'effort':
                continue
            value = np.asarray(value, dtype=float)
            if value.shape != (len(t), len(names)):
                raise TrajectoryRejected(f'{name} shape', value.shape,
                                         f'({len(t)}, {len(names)})')
            if not np.all(np.isfinite(value)):
                raise TrajectoryRejected(name, 'non-finite values', 'finite numbers')
        if not np.all(np.isfinite(t)) or t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
            raise TrajectoryRejected('time_from_start', t.tolist()[:5],
                                     'finite, >= 0 and strictly increasing')
        if t[-1] > self.settings.max_duration:
            raise TrajectoryRejected('duration', float(t[-1]),
                                     f'[0, {self.settings.max_duration:g}] s (max_duration)')
        if limits:
            self._check_limits(reference)
        distance = float(np.max(np.abs(np.asarray(reference.position)[0] - self.q)))
        if start and distance > self.settings.start_tolerance:
            raise TrajectoryRejected('start distance from the current state', distance,
                                     f'[0, {self.settings.start_tolerance:g}]')

    def _limit_excess(self, position: np.ndarray, velocity: np.ndarray):
        """(quantity, relative excess, values, allowed) of the position and velocity limits.

        The excess is per sample and joint, > 0 where a limit is broken (beyond a rounding
        slack of 1e-9 relative).
        """
        bounds = self.robot.limits.array('position')
        span = np.maximum(bounds[:, 1] - bounds[:, 0], 1e-12)
        slack = 1e-9 * np.maximum(np.abs(bounds), 1.0)
        yield ('position', np.maximum(bounds[:, 0] - slack[:, 0] - position,
                                      position - bounds[:, 1] - slack[:, 1]) / span,
               position, [f'[{a:.6g}, {b:.6g}]' for a, b in bounds])
        limit = self.robot.limits.array('velocity')
        yield ('velocity', np.abs(velocity) / (limit * (1.0 + 1e-9)) - 1.0, velocity,
               [f'{b:.6g}' for b in limit])

    @staticmethod
    def _worst(excess: np.ndarray) -> Optional[tuple[int, int, int]]:
        """(sample, joint, samples of that joint over) of the largest excess > 0, or None."""
        bad = excess > 0.0
        if not np.any(bad):
            return None
        k, j = np.unravel_index(int(np.argmax(np.where(bad, excess, -np.inf))), bad.shape)
        return int(k), int(j), int(np.sum(bad[:, j]))

    def _check_limits(self, reference: Reference) -> None:
        """Refuse points outside the position, velocity or torque limits (the worst named)."""
        checks = list(self._limit_excess(np.asarray(reference.position, dtype=float),
                                         np.asarray(reference.velocity, dtype=float)))
        if reference.effort is not None:
            limit = self.robot.limits.array('torque')
            effort = np.asarray(reference.effort, dtype=float)
            checks.append(('effort', np.abs(effort) / (limit * (1.0 + 1e-9)) - 1.0, effort,
                           [f'{b:.6g} (its torque limit)' for b in limit]))
        for quantity, excess, values, allowed in checks:
            worst = self._worst(excess)
            if worst is not None:
                k, j, count = worst
                raise TrajectoryRejected(
                    f'{self.robot.joint_names[j]} {quantity}', float(values[k, j]),
                    allowed[j], f'point {k} at {float(reference.t[k]):.6g} s, the worst of '
                    f'{count} points over the limit')

    def check_interpolated(self, times: np.ndarray, q_ref: np.ndarray,
                           qd_ref: np.ndarray) -> None:
        """Refuse a motion whose interpolation between the points leaves the limits.

        The points may all be inside the position and velocity limits while the quintic
        through them (positions, velocities and accelerations of two points) is not:
        ``times``, ``q_ref``, ``qd_ref`` are the servo-step samples of that quintic, as
        executed.
        """
        for quantity, excess, values, allowed in self._limit_excess(q_ref, qd_ref):
            worst = self._worst(excess)
            if worst is not None:
                k, j, _ = worst
                raise TrajectoryRejected(
                    f'{self.robot.joint_names[j]} interpolated {quantity}',
                    float(values[k, j]), allowed[j],
                    f'between the points, at {float(times[k]):.6g} s: the motion through '
                    'the points leaves the limit although the points keep it')

    @property
    def substeps(self) -> int:
        """Servo steps per control step."""
        return self._substeps

    def plan_steps(self, reference: Reference, window: Optional[float] = None,
                   limits: bool = True, phase: float = 0.0):
        """Sample the reference: (end times, q_ref, qd_ref, feed-forward, q_end).

        Raises TrajectoryRejected if the samples leave the limits (``check_interpolated``;
        not with ``limits`` off).

        ``phase`` [0, dt): the trajectory's time at the start of the first step (a
        trajectory that arrived between two steps).
        ``times`` (K,) are the ends of the control steps, ``q_end`` (K, n) the reference
        there, against which the state after each step is compared; the drive acts on
        ``q_ref``, ``qd_ref`` and the feed-forward (K S, n), sampled at the start of each
        servo step.
        """
        window = self.settings.residual_window if window is None else window
        dt = self.settings.dt
        count = int(math.ceil((reference.duration + window) / dt - 1e-9))
        starts = phase + np.arange(count * self._substeps) * (dt / self._substeps)
        # After its last point the reference holds that point: sampled (and its inverse
        # dynamics computed) once, then repeated over the residual window.
        moving = int(np.searchsorted(starts, reference.duration, side='right'))
        repeat = max(len(starts) - moving - 1, 0)
        sampled = np.append(starts[:moving], reference.duration) if repeat else starts
        q_ref, qd_ref, qdd_ref, effort = sample_reference(reference, sampled)
        if limits:
            self.check_interpolated(sampled, q_ref, qd_ref)
        mode = self.settings.feed_forward
        if mode == 'trajectory' and effort is not None:
            feed_forward = effort
        elif mode == 'none':
            feed_forward = np.zeros_like(q_ref)
        else:
            feed_forward = self.robot.inverse_dynamics(q_ref, qd_ref, qdd_ref)
        q_ref, qd_ref, feed_forward = (np.vstack([a, np.repeat(a[-1:], repeat, 0)])
                                       for a in (q_ref, qd_ref, feed_forward))
        ends = phase + (np.arange(count) + 1) * dt
        return ends, q_ref, qd_ref, feed_forward, sample_reference(reference, ends)[0]

    def coarse(self, values: np.ndarray) -> np.ndarray:
        """Pick the rows (K S, ...) of the last servo step of each control step (K, ...)."""
        return values[self._substeps - 1::self._substeps]

    def step_many(self, q_ref: np.ndarray, qd_ref: np.ndarray, feed_forward: np.ndarray):
        """Advance one servo step per row; return (q, qd, tau, tool acc, saturated) per row.

        Raises:
            UnreachableError: The simulated robot left the model's workspace.
        """
        count, n = q_ref.shape
        out_q, out_qd, out_tau = (np.empty((count, n)) for _ in range(3))
        out_acc = np.empty((count, 3))
        saturated = np.zeros(count, dtype=np.bool_)
        dt = self.settings.dt / self._substeps
        if self._compiled:
            from bspline_pnp.robots import delta_kernels
            done = delta_kernels.simulate(
                self.robot.kernel_parameters, dt, self.q, self.qd,
                np.ascontiguousarray(q_ref), np.ascontiguousarray(qd_ref),
                np.ascontiguousarray(feed_forward), self._kp, self._kd, self._limits, out_q,
                out_qd, out_tau, out_acc, saturated)
            if done < count:
                raise UnreachableError(np.full(3, math.nan), 'the simulated robot left the '
                                       'workspace (forearms cannot close)', done * dt)
            return out_q, out_qd, out_tau, out_acc, saturated
        dynamics = self._dynamics
        for k in range(count):
            tau = feed_forward[k] + self._kp * (q_ref[k] - self.q) + self._kd * (
                qd_ref[k] - self.qd)
            clipped = np.clip(tau, -self._limits, self._limits)
            saturated[k] = bool(np.any(clipped != tau))
            first, out_acc[k] = dynamics(self.q, self.qd, clipped)
            self.q, self.qd = rk4_step(lambda q, qd: dynamics(q, qd, clipped)[0], self.q,
                                       self.qd, dt, first)
            out_q[k], out_qd[k], out_tau[k] = self.q, self.qd, clipped
        return out_q, out_qd, out_tau, out_acc, saturated

    def _dynamics(self, q, qd, tau):
        reference = getattr(self.robot, 'forward_dynamics_pinocchio', None)
        if self.settings.backend == 'pinocchio' and reference is not None:
            qdd = reference(q, qd, tau)
            return qdd, self.robot.tip_acceleration(q, qd, qdd)
        return self.robot.dynamics(q, qd, tau)

    def execute(self, reference: Reference, window: Optional[float] = None,
                limits: bool = True) -> MoveRecord:
        """Run a whole move and the residual window after it (batch mode).

        ``limits`` off lets a study run a move beyond the joint position, velocity or torque
        limits (the torque is still clipped at its limit, and counted); the node never does.
        """
        self.check(reference, limits)
        times, q_ref, qd_ref, feed_forward, q_end = self.plan_steps(reference, window, limits)
        q, qd, tau, acc, saturated = self.step_many(q_ref, qd_ref, feed_forward)
        u_axis = move_axis(self.robot, reference)
        excitation = np.column_stack([acc @ u_axis, acc[:, 2]])
        servo = self.settings.dt / self._substeps
        end_effector, _ = self.settings.compliance.respond(excitation, servo)
        return MoveRecord(times, *(self.coarse(a) for a in (q, qd, tau, feed_forward)), q_end,
                          self.coarse(acc), self.coarse(end_effector),
                          self.any_per_step(saturated), reference.duration, u_axis,
                          excitation, servo)

    def any_per_step(self, flags: np.ndarray) -> np.ndarray:
        """Whether any servo step of each control step is flagged, (K,)."""
        return np.any(flags.reshape(-1, self._substeps), axis=1)


def base_frame_acceleration(tool: np.ndarray, u_axis: np.ndarray,
                            modal: np.ndarray) -> np.ndarray:
    """End-effector acceleration (K, 3) in the base frame.

    The tool point's acceleration (K, 3) with its u and z parts replaced by the modes'
    end-effector accelerations (K, 2) along u and v.
    """
    z = np.array([0.0, 0.0, 1.0])
    return (tool - np.outer(tool @ u_axis, u_axis) - np.outer(tool @ z, z)
            + np.outer(modal[:, 0], u_axis) + np.outer(modal[:, 1], z))


def move_axis(robot: Robot, reference: Reference) -> np.ndarray:
    """Return the horizontal unit vector from the first to the last point (x if equal)."""
    ends, _ = robot.forward_kinematics(np.asarray(reference.position)[[0, -1]])
    horizontal = np.array([ends[1, 0] - ends[0, 0], ends[1, 1] - ends[0, 1], 0.0])
    norm = float(np.linalg.norm(horizontal))
    return horizontal / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class Chunk:
    """The steps one ``Session.advance`` made.

    Attributes:
        t: Simulated time at the end of each step [s], (K,).
        position, velocity, torque: Joint state after each step and the torque during it.
        end_effector: End-effector acceleration in the base frame [m/s^2], (K, 3).
        summaries: Summaries of the moves that ended (their residual window closed) here.
        faults: What went wrong in the integration here (the move was stopped and the
            robot holds where it was before the failing steps); empty normally.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    end_effector: np.ndarray
    summaries: list
    faults: list = field(default_factory=list)


#: A trajectory that arrives during a move may start this far behind the robot (the time
#: its delivery takes, times each joint's speed), beyond the start tolerance [s].
DELIVERY = 0.02


class Session:
    """A running simulation: holds still, executes trajectories, reports each move.

    A new trajectory replaces the one being executed at once (as ros2_control's
    joint_trajectory_controller does with a new goal), timed from its arrival: a
    trajectory holding the rest of the executing one, then more, continues it seamlessly.
    It must start at the current state, or (a first point after time 0) is reached from it
    by a quintic; a rejected one changes nothing.
    """

    def __init__(self, robot: Robot, settings: SimulationSettings, home: np.ndarray):
        """Start at rest, holding ``home``."""
        self.simulator = Simulator(robot, settings, home)
        self.robot = robot
        self.settings = settings
        self.time = 0.0
        self._hold = np.array(home, dtype=float)
        self._hold_effort = self._holding_torque(self._hold)
        self._move = None
        self._pending = []  # summaries of replaced moves, handed out by the next advance
        self._mode = np.zeros((2, 2))
        self._u = np.array([1.0, 0.0, 0.0])

    def update(self, settings: SimulationSettings) -> None:
        """Apply other settings at once: gains, compliance, tolerances, limits, backend.

        The move being executed keeps the feed-forward and residual window it was sampled
        with; the next trajectory uses the new ones. ``dt`` and ``servo_period`` cannot
        change.

        Raises:
            InvalidRequestError: Another dt or servo period, or gains not one per joint.
        """
        for name in ('dt', 'servo_period'):
            if getattr(settings, name) != getattr(self.settings, name):
                raise InvalidRequestError(name, getattr(settings, name),
                                          f'{getattr(self.settings, name):g} (read-only)')
        self.simulator.update(settings)
        self.settings = settings
        if self._move is None:
            self._hold_effort = self._holding_torque(self._hold)

    @property
    def executing(self) -> bool:
        """Whether a move (or its residual window) is running."""
        return self._move is not None

    @property
    def moving(self) -> bool:
        """Whether a trajectory is running (before its last point: not its residual window)."""
        move = self._move
        return move is not None and not (move['parts'] and move['times'][
            move['cursor'] - 1] >= move['reference'].duration)

    def _holding_torque(self, q: np.ndarray) -> np.ndarray:
        if self.settings.feed_forward == 'none':
            return np.zeros(len(q))
        return self.robot.gravity(q[None])[0]

    def submit(self, reference: Reference) -> None:
        """Start executing a trajectory now (raises TrajectoryRejected; nothing changes then).

        A move whose trajectory has been executed but whose residual window is still open
        is reported now, with the window it had (``window`` in its summary); a move cut
        short during its trajectory is not reported.
        """
        self.start(self.prepare(reference))

    def prepare(self, reference: Reference, arrival: Optional[float] = None,
                stamped: bool = False) -> dict:
        """Check a trajectory and sample it for execution (raises TrajectoryRejected).

        The costly half of ``submit``, which changes nothing: a node may run it away from
        its control loop, then ``start`` the result. ``arrival``: the simulated time at
        which the trajectory arrived, from which its times run (None: from its start);
        ``stamped``: that time is its header.stamp's, not its receipt's.
        """
        self.simulator.check(reference, start=False)  # checked where it starts
        dt = self.settings.dt
        # the first step at or after its arrival, and the trajectory's time there
        grid = None if arrival is None else math.ceil(arrival / dt - 1e-9) * dt
        phase = 0.0 if arrival is None else grid - arrival
        times, q_ref, qd_ref, feed_forward, q_end = self.simulator.plan_steps(
            reference, phase=phase)
        return {'reference': reference, 'q_ref': q_ref, 'qd_ref': qd_ref,
                'feed_forward': feed_forward, 'q_end': q_end, 'times': times,
                'arrival': grid, 'phase': phase, 'stamped': stamped}

    def start(self, prepared: dict) -> None:
        """Start executing a prepared trajectory now (replacing any; see ``submit``).

        As a joint_trajectory_controller times a trajectory from its stamp or its
        receipt, a trajectory runs from its ``arrival``: taken in later, it starts that far
        into its points (at rest, one to start on receipt starts at its beginning).
        Before its first point (a time_from_start > 0) the drive follows a quintic from
        the simulated state (position, velocity, zero acceleration) to that point, as
        the controller interpolates from its state; otherwise the reference at the start
        must be within the start tolerance of the simulated state (during a move, of the
        reference the drive follows, plus the way each joint covers in ``DELIVERY``).

        Raises:
            TrajectoryRejected: The reference at the start is no longer within the start
                tolerance of the simulated state (the robot moved while it was prepared),
                or the way to the first point leaves the limits.
        """
        reference = prepared['reference']
        dt, sub = self.settings.dt, self.simulator.substeps
        times = prepared['times']
        arrival = prepared.get('arrival')
        previous = self._move
        moving = self.moving
        # What arrived runs from its arrival (its stamp, or its receipt). One to start on
        # receipt that a robot at rest took in late starts at its beginning, as the
        # controller times such a trajectory from its first sample.
        offset = max(self.time - arrival, 0.0) if arrival is not None else 0.0
        first = min(int(round(offset / dt)), len(times) - 1)
        if not moving and not prepared.get('stamped', False):
            first = 0
        phase = prepared.get('phase', 0.0)
        if phase + first * dt < float(reference.t[0]) - 1e-12:
            prepared = self._bridged(prepared, first)
        else:
            # During a move it joins what the drive follows (not the state, which lags it),
            # up to the way each joint covers while the trajectory is delivered.
            here, slack = self.simulator.q, 0.0
            if moving:
                row = max(previous['cursor'] * sub - 1, previous['first'] * sub)
                here = previous['q_ref'][row]
                slack = np.abs(previous['qd_ref'][row]) * DELIVERY
            gap = np.abs(prepared['q_ref'][first * sub] - here) - slack
            if np.max(gap) > self.settings.start_tolerance:
                j = int(np.argmax(gap))
                raise TrajectoryRejected(
                    'start distance from the current state',
                    float(abs(prepared['q_ref'][first * sub][j] - here[j])),
                    f'[0, {self.settings.start_tolerance + float(np.max(slack)):g}]',
                    f'the furthest joint: {self.robot.joint_names[j]}' + (
                        f' (allowed: start_tolerance + its speed x '
                        f'{DELIVERY:g} s)' if moving else ''))
        if previous is not None and previous['parts'] and not moving:  # in its window
            self._pending.append(self._finish(previous))
        self._u = move_axis(self.robot, reference)
        self._move = dict(prepared, cursor=first, first=first, parts=[])

    def _bridged(self, prepared: dict, first: int) -> dict:
        """Replace the samples before the first point with the way there from the state."""
        reference = prepared['reference']
        dt, sub = self.settings.dt, self.simulator.substeps
        t0 = float(reference.t[0])
        phase = prepared.get('phase', 0.0)
        begin = phase + first * dt
        starts = phase + np.arange(first * sub, len(prepared['q_ref'])) * (dt / sub)
        rows = first * sub + int(np.searchsorted(starts, t0))
        servo = starts[:rows - first * sub]
        ends = phase + (np.arange(first, len(prepared['times'])) + 1) * dt
        steps = first + int(np.searchsorted(ends, t0))
        control = ends[:steps - first]
        n = len(self.simulator.q)
        here = (self.simulator.q, self.simulator.qd, np.zeros(n))
        there = (reference.position[0], reference.velocity[0], reference.acceleration[0])

        def way(at):
            count = len(at)
            ends_of = [np.broadcast_to(v, (count, n)) for v in (*here, *there)]
            return quintic(at, np.full(count, begin), np.full(count, t0), *ends_of)
        q, qd, qdd = way(servo)
        self.simulator.check_interpolated(servo, q, qd)
        out = {key: (value.copy() if isinstance(value, np.ndarray) else value)
               for key, value in prepared.items()}
        out['q_ref'][first * sub:rows] = q
        out['qd_ref'][first * sub:rows] = qd
        if self.settings.feed_forward == 'none':
            out['feed_forward'][first * sub:rows] = 0.0
        elif len(servo):
            out['feed_forward'][first * sub:rows] = self.robot.inverse_dynamics(q, qd, qdd)
        if len(control):
            out['q_end'][first:steps] = way(control)[0]
        return out

    def advance(self, steps: int) -> Chunk:
        """Simulate ``steps`` steps of dt (holding, or executing the current move)."""
        dt = self.settings.dt
        sub = self.simulator.substeps
        q_ref, qd_ref, feed_forward = (np.empty((steps * sub, len(self._hold)))
                                       for _ in range(3))
        segments = []  # (move, first step, count) for the steps that belong to a move
        k = 0
        move = self._move
        while k < steps:
            if move is not None and move['cursor'] < len(move['times']):
                count = min(steps - k, len(move['times']) - move['cursor'])
                rows = slice(move['cursor'] * sub, (move['cursor'] + count) * sub)
                into = slice(k * sub, (k + count) * sub)
                q_ref[into] = move['q_ref'][rows]
                qd_ref[into] = move['qd_ref'][rows]
                feed_forward[into] = move['feed_forward'][rows]
                segments.append((move, k, count))
                move['cursor'] += count
                k += count
                if move['cursor'] == len(move['times']):
                    final = move['reference'].position[-1]
                    self._hold, self._hold_effort = final, self._holding_torque(final)
                    move = None
            else:
                rest = slice(k * sub, None)
                q_ref[rest], qd_ref[rest], feed_forward[rest] = (self._hold, 0.0,
                                                                 self._hold_effort)
                k = steps
        saved = (self.simulator.q.copy(), self.simulator.qd.copy(), self._mode.copy())
        try:
            with np.errstate(all='ignore'):
                q, qd, tau, acc, saturated = self.simulator.step_many(q_ref, qd_ref,
                                                                      feed_forward)
            finite = all(np.all(np.isfinite(a)) for a in (q, qd, tau, acc))
            fault = self._past_a_stop(q) if finite else 'the integration gave non-finite values'
        except (UnreachableError, ArithmeticError, np.linalg.LinAlgError, ValueError) as error:
            fault = f'{type(error).__name__}: {error}'
        if fault is not None:
            return self._stop_after_fault(saved, steps, fault)
        excitation = np.column_stack([acc @ self._u, acc[:, 2]])
        response, self._mode = self.settings.compliance.respond(excitation, dt / sub,
                                                                self._mode)
        coarse = self.simulator.coarse
        q, qd, tau, tool, response = (coarse(a) for a in (q, qd, tau, acc, response))
        saturated = self.simulator.any_per_step(saturated)
        end_effector = base_frame_acceleration(tool, self._u, response)
        summaries, self._pending = self._pending, []
        for segment_move, first, count in segments:
            rows = slice(first, first + count)
            segment_move['parts'].append((q[rows], qd[rows], tau[rows], tool[rows],
                                          response[rows], saturated[rows],
                                          excitation[first * sub:(first + count) * sub]))
            if segment_move['cursor'] == len(segment_move['times']):
                summaries.append(self._finish(segment_move))
        if self._move is not None and self._move['cursor'] == len(self._move['times']):
            self._move = None
        times = self.time + dt * np.arange(1, steps + 1)
        self.time = float(times[-1])
        return Chunk(times, q, qd, tau, end_effector, summaries)

    def _past_a_stop(self, q: np.ndarray) -> Optional[str]:
        """Name the first joint that went past its end stop, or None.

        The end stops sit ``HARD_STOP_MARGIN`` of each joint's range beyond its position
        limits (as a robot's mechanical stops lie beyond its software limits): tracking
        may overshoot a limit that the plan reaches by a little.

        The robot then stops at the last state inside the limits and holds it, like a
        drive whose axis meets its end stop; the next valid trajectory executes normally.
        """
        bounds = self.robot.limits.array('position')
        margin = HARD_STOP_MARGIN * (bounds[:, 1] - bounds[:, 0])
        outside = (q < bounds[:, 0] - margin) | (q > bounds[:, 1] + margin)
        if not np.any(outside):
            return None
        row, joint = np.argwhere(outside)[0]
        low, high = bounds[joint]
        return (f'joint {self.robot.joint_names[joint]} reached its hard stop at '
                f'{q[row, joint]:.6g} (limits [{low:.6g}, {high:.6g}])')

    def _stop_after_fault(self, saved, steps: int, fault: str) -> Chunk:
        """Drop the move, restore the last finite state at rest and hold it for ``steps``."""
        q, _, _ = saved
        self.simulator.q, self.simulator.qd = q.copy(), np.zeros_like(q)
        self._mode = np.zeros((2, 2))
        stopped = 'the move was stopped' if self._move is not None else 'while holding'
        self._move = None
        self._hold = q.copy()
        self._hold_effort = self._holding_torque(q)
        dt = self.settings.dt
        times = self.time + dt * np.arange(1, steps + 1)
        self.time = float(times[-1])
        summaries, self._pending = self._pending, []
        return Chunk(times, np.tile(q, (steps, 1)), np.zeros((steps, len(q))),
                     np.tile(self._hold_effort, (steps, 1)), np.zeros((steps, 3)), summaries,
                     [f'{fault} at t = {self.time:.6g} s ({stopped}; holding the last '
                      'good state: finite, inside the joint limits)'])

    def _finish(self, move) -> dict:
        parts = [np.concatenate(p) for p in zip(*move['parts'])]
        # all steps from its start, or those made before it was replaced
        done = slice(move['first'], move['cursor'])
        feed_forward = self.simulator.coarse(move['feed_forward'])[done]
        record = MoveRecord(move['times'][done], parts[0], parts[1], parts[2], feed_forward,
                            move['q_end'][done], parts[3], parts[4], parts[5],
                            move['reference'].duration, self._u, parts[6],
                            self.settings.dt / self.simulator.substeps)
        return summarize(record, self.robot.joint_names, self.settings)
