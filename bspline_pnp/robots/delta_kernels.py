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

r"""Compiled (numba) kernels of the Delta's closed-chain dynamics and of its simulation loop.

The same model as ``DeltaRobot.forward_dynamics_pinocchio`` (the Pinocchio tree reduced
through the closed-chain Jacobian), in scalar arithmetic so that a simulation step costs
microseconds: with the forearm matrix S (rows :math:`s_i`), D = diag(:math:`s_i\cdot
E'_i`), J = S^{-1} D and the drift :math:`a_0 = S^{-1}c`,
:math:`(I_a 1 + m_p J^T J)\,\ddot\theta = \tau + g_a\cos\theta - m_p J^T(a_0 + g\hat z)`
and the tool acceleration is :math:`J\ddot\theta + a_0`. Tests compare it with the
Pinocchio form to 1e-12.

``PARAMETERS`` layout: upper arm L, base minus platform radius, forearm l, arm axis
inertia, arm gravity moment, platform mass, tool inertia, gravity, cos and sin of the
three arm azimuths.
"""

import math

from bspline_pnp.motion import profile_kernels
from bspline_pnp.robots import joint_timing, sample_kernels
import numba
import numpy as np


@numba.njit(cache=True)
def _inverse3(m, out):
    a, b, c = m[0, 0], m[0, 1], m[0, 2]
    d, e, f = m[1, 0], m[1, 1], m[1, 2]
    g, h, i = m[2, 0], m[2, 1], m[2, 2]
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    out[0, 0], out[0, 1], out[0, 2] = c0 / det, (c * h - b * i) / det, (b * f - c * e) / det
    out[1, 0], out[1, 1], out[1, 2] = c1 / det, (a * i - c * g) / det, (c * d - a * f) / det
    out[2, 0], out[2, 1], out[2, 2] = c2 / det, (b * g - a * h) / det, (a * e - b * d) / det
    return det


@numba.njit(cache=True)
def dynamics(p, q, qd, tau, qdd, acceleration):
    """Motor accelerations qdd (n,) and tool acceleration (3,) of one state; False if invalid.

    Args:
        p: Parameters (see the module docs), shape (14,).
        q: Motor positions, shape (3,) or (4,) with the tool axis.
        qd: Motor rates.
        tau: Motor torques.
        qdd: Output, motor accelerations.
        acceleration: Output, tool acceleration [m/s^2].
    """
    length, gap, forearm = p[0], p[1], p[2]
    centres = np.empty((3, 3))
    d1 = np.empty((3, 3))
    d2 = np.empty((3, 3))
    for i in range(3):
        cp, sp = p[8 + i], p[11 + i]
        ct, st = math.cos(q[i]), math.sin(q[i])
        ex, ey, ez = length * ct * cp, length * ct * sp, -length * st
        centres[i, 0], centres[i, 1], centres[i, 2] = ex + gap * cp, ey + gap * sp, ez
        d1[i, 0], d1[i, 1], d1[i, 2] = -length * st * cp, -length * st * sp, -length * ct
        d2[i, 0], d2[i, 1], d2[i, 2] = -ex, -ey, -ez
    # Platform: the lower intersection of the spheres of radius l about the centres.
    ex = centres[1] - centres[0]
    d = math.sqrt(ex[0] ** 2 + ex[1] ** 2 + ex[2] ** 2)
    ex = ex / d
    w = centres[2] - centres[0]
    ii = ex[0] * w[0] + ex[1] * w[1] + ex[2] * w[2]
    ey = w - ii * ex
    j = math.sqrt(ey[0] ** 2 + ey[1] ** 2 + ey[2] ** 2)
    ey = ey / j
    ez = np.array([ex[1] * ey[2] - ex[2] * ey[1], ex[2] * ey[0] - ex[0] * ey[2],
                   ex[0] * ey[1] - ex[1] * ey[0]])
    x = d / 2.0
    y = (ii * ii + j * j - 2.0 * ii * x) / (2.0 * j)
    h2 = forearm * forearm - x * x - y * y
    if h2 < 0.0:
        return False
    h = -math.sqrt(h2) if ez[2] > 0.0 else math.sqrt(h2)
    platform = centres[0] + x * ex + y * ey + h * ez
    s = np.empty((3, 3))
    diagonal = np.empty(3)
    for i in range(3):
        s[i] = platform - centres[i]
        diagonal[i] = s[i, 0] * d1[i, 0] + s[i, 1] * d1[i, 1] + s[i, 2] * d1[i, 2]
    inverse = np.empty((3, 3))
    if _inverse3(s, inverse) == 0.0:
        return False
    jac = inverse * diagonal[np.newaxis, :]
    velocity = jac @ qd[:3]
    bias = np.empty(3)
    for i in range(3):
        rel = velocity - d1[i] * qd[i]
        bias[i] = (s[i, 0] * d2[i, 0] + s[i, 1] * d2[i, 1] + s[i, 2] * d2[i, 2]) * qd[i] ** 2 \
            - (rel[0] ** 2 + rel[1] ** 2 + rel[2] ** 2)
    drift = inverse @ bias
    load = drift.copy()
    load[2] += p[7]
    mass = p[5] * (jac.T @ jac)
    rhs = np.empty(3)
    for i in range(3):
        mass[i, i] += p[3]
        rhs[i] = tau[i] + p[4] * math.cos(q[i]) - p[5] * (
            jac[0, i] * load[0] + jac[1, i] * load[1] + jac[2, i] * load[2])
    inverse_mass = np.empty((3, 3))
    _inverse3(mass, inverse_mass)
    arm = inverse_mass @ rhs
    qdd[:3] = arm
    if q.shape[0] > 3:
        qdd[3] = tau[3] / p[6]
    acceleration[:] = jac @ arm + drift
    return True


@numba.njit(cache=True)
def simulate(p, dt, q, qd, q_ref, qd_ref, feed_forward, kp, kd, tau_limit, positions,
             velocities, torques, accelerations, saturated):
    """Closed-loop steps (feed-forward plus PD, torque held over each step, RK4).

    Step k uses the reference row k; the outputs row k hold the state after the step
    and the torque applied during it. Returns the number of steps done (fewer than asked
    if the forearms could not close: the state left the model's workspace).
    """
    n = q.shape[0]
    k1q, k1v = np.empty(n), np.empty(n)
    k2v, k3v, k4v = np.empty(n), np.empty(n), np.empty(n)
    tau = np.empty(n)
    acc = np.empty(3)
    acc_end = np.empty(3)
    for k in range(q_ref.shape[0]):
        any_saturated = False
        for i in range(n):
            value = feed_forward[k, i] + kp[i] * (q_ref[k, i] - q[i]) + kd[i] * (
                qd_ref[k, i] - qd[i])
            if value > tau_limit[i]:
                value, any_saturated = tau_limit[i], True
            elif value < -tau_limit[i]:
                value, any_saturated = -tau_limit[i], True
            tau[i] = value
        if not dynamics(p, q, qd, tau, k1v, acc):
            return k
        k1q[:] = qd
        if not dynamics(p, q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, tau, k2v, acc_end):
            return k
        k2q = qd + 0.5 * dt * k1v
        if not dynamics(p, q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, tau, k3v, acc_end):
            return k
        k3q = qd + 0.5 * dt * k2v
        if not dynamics(p, q + dt * k3q, qd + dt * k3v, tau, k4v, acc_end):
            return k
        k4q = qd + dt * k3v
        q += dt / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
        qd += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        positions[k] = q
        velocities[k] = qd
        torques[k] = tau
        accelerations[k] = acc
        saturated[k] = any_saturated
    return q_ref.shape[0]


@numba.njit(cache=True, error_model='numpy')
def joint_motion(p, tool_offset, threshold, position, velocity, acceleration, jerk, q, qd, qdd,
                 qddd, tau, gravity, angles):
    """Closed-form IK, exact joint derivatives to jerk and feed-forward torque, per sample.

    The formulas of ``DeltaRobot.joint_motion`` and ``motion_torques`` in scalar form
    (elbow-out branch, forearm s_i, elbow derivatives E', E'' = -E, E''' = -E').

    Args:
        p: Parameters (see the module docs), shape (14,).
        tool_offset: Tool point below the platform centre [m].
        threshold: Smallest allowed singularity measure.
        position: Tool positions (N, 3); velocity, acceleration, jerk likewise.
        q: Output arm angles in the first three columns of (N, 3) or (N, 4) (a tool
            axis's column is the caller's); qd, qdd, qddd likewise.
        tau: Output feed-forward torques of the arms, likewise.
        gravity: Output holding torques of the arms, likewise.
        angles: Whether q is written (the arm angles cost two inverse trigonometric
            functions an arm; the joint-limit timing needs their derivatives only).

    Returns:
        -1 when every sample is fine, else the first sample that is unreachable or too
        close to a singularity (the caller's NumPy form then names the reason).
    """
    length, gap, forearm = p[0], p[1], p[2]
    inertia, moment, mass, g = p[3], p[4], p[5], p[7]
    serial_scale = 1.0 / (forearm * length)
    volume = forearm ** 3
    reach = forearm ** 2 - length ** 2
    s = np.empty((3, 3))
    d1 = np.empty((3, 3))
    d2 = np.empty((3, 3))
    cosine = np.empty(3)
    for k in range(position.shape[0]):
        x, y, z = position[k, 0], position[k, 1], position[k, 2] + tool_offset
        serial = 1e300
        for i in range(3):
            cp, sp = p[8 + i], p[11 + i]
            radial = x * cp + y * sp - gap
            tangent = -x * sp + y * cp
            big_a, big_b = -2.0 * length * radial, 2.0 * length * z
            big_c = reach - radial ** 2 - tangent ** 2 - z ** 2
            rho = math.sqrt(big_a * big_a + big_b * big_b)
            if not (rho > 0.0 and abs(big_c) <= rho):
                return k
            inv_rho = 1.0 / rho  # one division per factor: they are most of a sample's cost
            c = big_c * inv_rho
            if angles:
                q[k, i] = math.atan2(big_b, big_a) + math.acos(c)
            # cos and sin of that sum from the parts (the sine of acos c is sqrt(1 - c^2))
            sn = math.sqrt((1.0 - c) * (1.0 + c))
            ct, st = (big_a * c - big_b * sn) * inv_rho, (big_b * c + big_a * sn) * inv_rho
            cosine[i] = ct
            ex, ey, ez = length * ct * cp, length * ct * sp, -length * st
            # forearm s_i, elbow derivatives E'_i (a) and E''_i = -E_i (b), in scalars so that
            # the chains below stay in registers
            s0, s1, s2 = x - gap * cp - ex, y - gap * sp - ey, z - ez
            a0, a1, a2 = -length * st * cp, -length * st * sp, -length * ct
            s[i, 0], s[i, 1], s[i, 2] = s0, s1, s2
            d1[i, 0], d1[i, 1], d1[i, 2] = a0, a1, a2
            d2[i, 0], d2[i, 1], d2[i, 2] = -ex, -ey, -ez
            serial = min(serial, abs(s0 * a0 + s1 * a1 + s2 * a2) * serial_scale)
        m00, m01, m02 = s[0, 0], s[0, 1], s[0, 2]
        m10, m11, m12 = s[1, 0], s[1, 1], s[1, 2]
        m20, m21, m22 = s[2, 0], s[2, 1], s[2, 2]
        c0, c1, c2 = m11 * m22 - m12 * m21, m12 * m20 - m10 * m22, m10 * m21 - m11 * m20
        det = m00 * c0 + m01 * c1 + m02 * c2
        if min(serial, abs(det) / volume) < threshold:
            return k
        vx, vy, vz = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        ax, ay, az = acceleration[k, 0], acceleration[k, 1], acceleration[k, 2]
        jx, jy, jz = jerk[k, 0], jerk[k, 1], jerk[k, 2]
        # J^T f = D S^-T f, and (S^-T f)_i is column i of S^-1 = adj(S) / det dotted with f:
        # (i0, i1, i2) below is that column of the adjugate.
        scale = mass / det
        fz = az + g
        for i in range(3):
            if i == 0:
                i0, i1, i2 = c0, c1, c2
            elif i == 1:
                i0, i1, i2 = m02 * m21 - m01 * m22, m00 * m22 - m02 * m20, m01 * m20 - m00 * m21
            else:
                i0, i1, i2 = m01 * m12 - m02 * m11, m02 * m10 - m00 * m12, m00 * m11 - m01 * m10
            s0, s1, s2 = s[i, 0], s[i, 1], s[i, 2]
            a0, a1, a2 = d1[i, 0], d1[i, 1], d1[i, 2]
            b0, b1, b2 = d2[i, 0], d2[i, 1], d2[i, 2]
            diagonal = s0 * a0 + s1 * a1 + s2 * a2
            inv_d = 1.0 / diagonal
            rate = (s0 * vx + s1 * vy + s2 * vz) * inv_d
            u0, u1, u2 = vx - a0 * rate, vy - a1 * rate, vz - a2 * rate
            rate2 = rate * rate
            second = (s0 * ax + s1 * ay + s2 * az - (s0 * b0 + s1 * b1 + s2 * b2) * rate2
                      + u0 * u0 + u1 * u1 + u2 * u2) * inv_d
            w0 = ax - b0 * rate2 - a0 * second
            w1 = ay - b1 * rate2 - a1 * second
            w2 = az - b2 * rate2 - a2 * second
            rate3 = rate2 * rate
            mixed = 3.0 * rate * second
            third = (s0 * (jx + a0 * rate3 - b0 * mixed) + s1 * (jy + a1 * rate3 - b1 * mixed)
                     + s2 * (jz + a2 * rate3 - b2 * mixed)
                     + 3.0 * (u0 * w0 + u1 * w1 + u2 * w2)) * inv_d
            qd[k, i], qdd[k, i], qddd[k, i] = rate, second, third
            moving = scale * (i0 * ax + i1 * ay + i2 * fz)
            lifted = scale * i2 * g
            holding = -moment * cosine[i]
            tau[k, i] = inertia * second + holding + diagonal * moving
            gravity[k, i] = holding + diagonal * lifted
    return -1


@numba.njit(cache=True, error_model='numpy', inline='always')
def _tool_axis(k, angle, rate, acceleration, jerk, tool_inertia, q, qd, qdd, qddd, tau,
               gravity):
    """Write sample k of the tool axis (column 3), which turns with the yaw.

    Its torque is its inertia times the yaw acceleration; it holds no gravity.
    """
    q[k, 3], qd[k, 3], qdd[k, 3], qddd[k, 3] = angle, rate, acceleration, jerk
    tau[k, 3] = tool_inertia * acceleration
    gravity[k, 3] = 0.0


@numba.njit(cache=True, error_model='numpy')
def path_motion(p, tool_offset, threshold, position, velocity, acceleration, jerk, yaw,
                tool_inertia, branch, t, q, qd, qdd, qddd, tau, gravity):
    """``joint_motion``, the tool axis's column from the yaw, and the first branch flip.

    Args:
        yaw: The yaw and its three derivatives (N, 4); used when q has a fourth column (a
            tool axis: it turns with the yaw, its torque is its inertia times the yaw
            acceleration, no gravity).
        tool_inertia: Inertia of the tool axis [kg m^2].
        branch: Tolerance, relative tolerance and largest step of ``first_flip``.
        t: Sample times (N,).

    Returns:
        (the first bad sample or -1, as ``joint_motion``; k n + j of the first branch flip
        or -1, found only when every sample is fine).
    """
    bad = joint_motion(p, tool_offset, threshold, position, velocity, acceleration, jerk, q,
                       qd, qdd, qddd, tau, gravity, True)
    if bad >= 0:
        return bad, -1
    if q.shape[1] == 4:
        for k in range(q.shape[0]):
            _tool_axis(k, yaw[k, 0], yaw[k, 1], yaw[k, 2], yaw[k, 3], tool_inertia, q, qd, qdd,
                       qddd, tau, gravity)
    flip = sample_kernels.first_flip(t, q, qd, qdd, branch[0], branch[1], branch[2],
                                     np.empty(2))
    return -1, flip


@numba.njit(cache=True, error_model='numpy')
def grid_timing(breaks, coeffs, t, duration, axes, origin, yaw_start, yaw_change, p,
                tool_offset, threshold, tool_inertia, limits, peaks):
    """Time a polynomial move by the joint limits on a grid, in one call.

    ``profile_kernels.sample_move`` at the times t (its arguments up to ``yaw_change``),
    the joint rates of ``path_motion`` (p to ``tool_inertia``, with a tool axis), then
    ``joint_timing.scaling_peaks`` of the motion into ``peaks`` (4, n) against ``limits``:
    the arithmetic of ``evaluate``, ``motion_and_torques`` and ``joint_cycle_time``. The
    arm angles are not made, nor searched for a branch flip: the timing needs their
    derivatives only, and the plan's own samples are checked for flips (the closed form
    has none while the platform is below the base: atan2 then never wraps).

    Returns:
        0 when ``peaks`` is filled, else 1 (a sample unreachable or singular, or gravity
        alone beyond a torque limit): the caller's general path then raises the typed
        error that names it.
    """
    count = t.shape[0]
    cartesian = np.empty((4, count, 3))
    yaw = np.empty((4, count))
    phase = np.empty((count, 4))
    profile_kernels.sample_move(breaks, coeffs, t, duration, axes, origin, yaw_start,
                                yaw_change, cartesian, yaw, phase)
    q, qd, qdd, qddd, tau, gravity = (np.empty((count, 4)), np.empty((count, 4)),
                                      np.empty((count, 4)), np.empty((count, 4)),
                                      np.empty((count, 4)), np.empty((count, 4)))
    if joint_motion(p, tool_offset, threshold, cartesian[0], cartesian[1], cartesian[2],
                    cartesian[3], q, qd, qdd, qddd, tau, gravity, False) >= 0:
        return 1
    for k in range(count):
        _tool_axis(k, yaw[0, k], yaw[1, k], yaw[2, k], yaw[3, k], tool_inertia, q, qd, qdd, qddd,
                   tau, gravity)
    dynamic = tau - gravity
    if joint_timing.scaling_peaks(qd, qdd, qddd, dynamic, gravity, limits, peaks) >= 0:
        return 1
    return 0


@numba.njit(cache=True, error_model='numpy')
def plan_joints(t, position, velocity, acceleration, jerk, yaw, yaw_rate, yaw_acceleration,
                yaw_jerk, p, tool_offset, threshold, tool_inertia, branch, check_period, low,
                high, bounds, q, qd, qdd, qddd, tau, gravity):
    """Make the joint samples of a plan's own samples and check them, in one call.

    ``path_motion`` of the samples (t to ``yaw_jerk``, as a plan holds them; p to branch,
    with a tool axis) into q to gravity (N, 4), then the test of ``model.check_limits``:
    positions within [low, high], and where ``bounds`` (4, n) has rows (the velocity,
    acceleration, jerk and torque bounds with their slack) those kept.

    Returns:
        0 when every sample is fine, else 1 (samples further apart than ``check_period``,
        a sample unreachable or singular, a branch flip or a limit exceeded): the
        caller's general path then checks on a grid, or raises the typed error.
    """
    count = t.shape[0]
    for k in range(count - 1):
        if t[k + 1] - t[k] > check_period:
            return 1
    rows = np.empty((count, 4))
    for k in range(count):
        rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3] = yaw[k], yaw_rate[k], \
            yaw_acceleration[k], yaw_jerk[k]
    bad, flip = path_motion(p, tool_offset, threshold, position, velocity, acceleration, jerk,
                            rows, tool_inertia, branch, t, q, qd, qdd, qddd, tau, gravity)
    if bad >= 0 or flip >= 0 or sample_kernels.outside(q, low, high):
        return 1
    if bounds.shape[0] == 4 and (
            sample_kernels.beyond(qd, bounds[0]) or sample_kernels.beyond(qdd, bounds[1])
            or sample_kernels.beyond(qddd, bounds[2]) or sample_kernels.beyond(tau, bounds[3])):
        return 1
    return 0


def warm_up() -> None:
    """Compile (or load from the cache) the simulator's kernels once, e.g. at installation.

    ``joint_motion`` is warmed up by ``DeltaRobot.warm_up``, with the planner's array types.
    """
    p = np.array([0.35, 0.15, 0.8, 0.25, 3.0, 1.5, 0.001, 9.81, 1.0, -0.5, -0.5, 0.0,
                  0.866, -0.866])
    q = np.array([0.5, 0.5, 0.5, 0.0])
    qd = np.zeros(4)
    dynamics(p, q, qd, np.zeros(4), np.empty(4), np.empty(3))
    rows = np.tile(q, (2, 1))
    simulate(p, 1e-3, q.copy(), qd.copy(), rows, np.zeros((2, 4)), np.zeros((2, 4)),
             np.ones(4), np.ones(4), np.full(4, 100.0), np.empty((2, 4)), np.empty((2, 4)),
             np.empty((2, 4)), np.empty((2, 3)), np.zeros(2, dtype=np.bool_))
