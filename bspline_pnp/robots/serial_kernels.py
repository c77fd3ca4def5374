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

r"""Compiled (numba) kinematics and dynamics of a serial chain, fed by a Pinocchio model.

A ``Chain`` holds what the kernels need of a chain of one-DOF revolute and prismatic
joints: each joint's placement in its parent (Pinocchio's ``jointPlacements``), its
motion axis, the body's mass, centre of mass, rotational inertia and the joint's
armature, the tip frame's placement in the last body, the base frame and gravity. The
kernels loop over the samples of a path in scalar arithmetic, so a sample costs a few
microseconds where a call into Pinocchio from Python costs several:

* ``kinematics``: tip position, rotation and the LOCAL_WORLD_ALIGNED Jacobian (linear
  rows :math:`z_j \times (p - o_j)` or :math:`z_j`, angular rows :math:`z_j` or 0),
  expressed in the base frame;
* ``newton``: the damped least squares of ``SerialRobot`` (the same iteration, task
  errors and tolerances) solved sample by sample;
* ``path_motion``: the IK along a path (each sample from the Taylor step of the one
  before, Newton) with each sample's joint rates, accelerations, torques and singularity
  measure, in one loop;
* ``inverse_condition``: the singularity measure of given Jacobians;
* ``tip_motion``: the tip's classical acceleration and angular acceleration for given
  joint accelerations, by the outward recursion of point kinematics (with zero joint
  accelerations it is the drift :math:`\dot J \dot q`);
* ``rnea``: inverse dynamics by the recursive Newton-Euler algorithm in body frames, as
  Pinocchio's ``rnea`` (armature included); ``path_motion`` gets the gravity torques in
  the same pass.

Tests compare every kernel with Pinocchio to 1e-10 on the shipped robots and on random
chains.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from bspline_pnp.robots import sample_kernels
from bspline_pnp.robots.sample_kernels import frozen
import numba
import numpy as np
import pinocchio as pin

REVOLUTE = 0
PRISMATIC = 1
#: Task codes of ``newton``: position, position and yaw, full pose.
TASK_CODES = {'position': 0, 'position_yaw': 1, 'pose': 2}
#: A singular Jacobian gives inf or nan (then refused by the caller's singularity check),
#: never an exception inside a kernel. Multiplies and adds may fuse (``contract``: the
#: SCARA's follow loop 6 % faster; results move by rounding only, 1e-13 in qdd).
_jit = numba.njit(cache=True, error_model='numpy', fastmath={'contract'})
#: Helpers inlined into the kernels that call them: every one on a sample's path. A call
#: passes each array of the chain and scratch tuples; the SCARA's follow loop took 3.5 us a
#: sample with none inlined, 2.55 with those that take the tuples, 2.15 with all (for about
#: 17 s more compilation of path_motion). The eigenvalue measure and the rotation log, off
#: the usual path, stay calls.
_inline = numba.njit(cache=True, error_model='numpy', fastmath={'contract'}, inline='always')


class Chain(NamedTuple):
    """A serial chain's parameters, arrays the kernels read (see the module docs)."""

    kind: np.ndarray        # (n,) REVOLUTE or PRISMATIC
    axis: np.ndarray        # (n, 3) unit axis in the joint frame
    rotation: np.ndarray    # (n, 3, 3) joint placement in the parent body
    offset: np.ndarray      # (n, 3)
    mass: np.ndarray        # (n,)
    com: np.ndarray         # (n, 3) centre of mass in the body frame
    inertia: np.ndarray     # (n, 3, 3) rotational inertia about the centre of mass
    armature: np.ndarray    # (n,)
    tip: np.ndarray         # (4, 4) tip frame in the last body
    base: np.ndarray        # (4, 4) base frame in the world
    gravity: np.ndarray     # (3,) in the world


def chain_of(model: pin.Model, tip_frame: int, base: pin.SE3) -> Chain:
    """Read the chain of a Pinocchio model whose joints form one chain ending at the tip.

    Raises:
        ValueError: A joint that is not one-DOF revolute or prismatic, a tree that is not
            one chain, or a tip frame not on the last body (the caller names the file).
    """
    n = model.njoints - 1
    if any(model.parents[i] != i - 1 for i in range(1, model.njoints)):
        raise ValueError('the moving joints must form one chain (each the child of the one '
                         'before it)')
    if model.frames[tip_frame].parentJoint != n:
        raise ValueError('the tip frame must be carried by the last joint of the chain')
    kind = np.empty(n, dtype=np.int64)
    axis = np.empty((n, 3))
    q = pin.neutral(model)
    for i in range(1, model.njoints):
        joint = model.joints[i]
        data = joint.createData()
        joint.calc(data, q[joint.idx_q:joint.idx_q + joint.nq])
        subspace = np.asarray(data.S).reshape(6)
        linear, angular = subspace[:3], subspace[3:]
        if joint.nq != 1 or joint.nv != 1 or (np.any(linear) and np.any(angular)):
            raise ValueError(f'joint {model.names[i]!r} ({joint.shortname()}) is not a '
                             'one-DOF revolute or prismatic joint')
        kind[i - 1] = REVOLUTE if np.any(angular) else PRISMATIC
        axis[i - 1] = angular if np.any(angular) else linear
    placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
    inertias = [model.inertias[i] for i in range(1, model.njoints)]
    return Chain(
        kind, axis, np.array([m.rotation for m in placements]),
        np.array([m.translation for m in placements]),
        np.array([float(b.mass) for b in inertias]), np.array([b.lever for b in inertias]),
        np.array([b.inertia for b in inertias]), np.asarray(model.armature, dtype=float).copy(),
        model.frames[tip_frame].placement.homogeneous.copy(), base.homogeneous.copy(),
        np.asarray(model.gravity.linear, dtype=float).copy())


@_inline
def _mm(a, b, out):
    """Set out = a b for (3, 3) matrices (out must be neither)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@_inline
def _cross(a, b, out):
    """Set out = a x b (out must be neither)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@_inline
def _bodies(chain, q, rotations, origins, axes, scratch, trig):
    """Rotations (n, 3, 3), origins (n, 3) and joint axes (n, 3) of the bodies, base frame.

    Also the tip: ``scratch[3, 0]`` holds its origin and ``scratch[4]`` its rotation
    (``scratch`` is (5, 3, 3)); ``trig`` (n, 2) the cosine and sine of each revolute
    joint's angle, which ``_rnea_one`` reads. Scalar arithmetic: nothing is allocated.
    """
    kind, axis, placement, shift, tip, base = (chain[0], chain[1], chain[2], chain[3],
                                               chain[8], chain[9])
    # The world in the base frame: R^T, -R^T p.
    r00, r01, r02 = base[0, 0], base[1, 0], base[2, 0]
    r10, r11, r12 = base[0, 1], base[1, 1], base[2, 1]
    r20, r21, r22 = base[0, 2], base[1, 2], base[2, 2]
    ox = -(r00 * base[0, 3] + r01 * base[1, 3] + r02 * base[2, 3])
    oy = -(r10 * base[0, 3] + r11 * base[1, 3] + r12 * base[2, 3])
    oz = -(r20 * base[0, 3] + r21 * base[1, 3] + r22 * base[2, 3])
    for j in range(kind.shape[0]):
        s, m = shift[j], placement[j]
        ox += r00 * s[0] + r01 * s[1] + r02 * s[2]
        oy += r10 * s[0] + r11 * s[1] + r12 * s[2]
        oz += r20 * s[0] + r21 * s[1] + r22 * s[2]
        t00 = r00 * m[0, 0] + r01 * m[1, 0] + r02 * m[2, 0]
        t01 = r00 * m[0, 1] + r01 * m[1, 1] + r02 * m[2, 1]
        t02 = r00 * m[0, 2] + r01 * m[1, 2] + r02 * m[2, 2]
        t10 = r10 * m[0, 0] + r11 * m[1, 0] + r12 * m[2, 0]
        t11 = r10 * m[0, 1] + r11 * m[1, 1] + r12 * m[2, 1]
        t12 = r10 * m[0, 2] + r11 * m[1, 2] + r12 * m[2, 2]
        t20 = r20 * m[0, 0] + r21 * m[1, 0] + r22 * m[2, 0]
        t21 = r20 * m[0, 1] + r21 * m[1, 1] + r22 * m[2, 1]
        t22 = r20 * m[0, 2] + r21 * m[1, 2] + r22 * m[2, 2]
        x, y, z = axis[j, 0], axis[j, 1], axis[j, 2]
        zx = t00 * x + t01 * y + t02 * z
        zy = t10 * x + t11 * y + t12 * z
        zz = t20 * x + t21 * y + t22 * z
        axes[j, 0], axes[j, 1], axes[j, 2] = zx, zy, zz
        if kind[j] == REVOLUTE:
            # T Rot(a, q) = c T + s T [a]x + (1 - c) (T a) a^T
            c, sn = math.cos(q[j]), math.sin(q[j])
            trig[j, 0], trig[j, 1] = c, sn
            v = 1.0 - c
            r00 = c * t00 + sn * (t01 * z - t02 * y) + v * zx * x
            r01 = c * t01 + sn * (t02 * x - t00 * z) + v * zx * y
            r02 = c * t02 + sn * (t00 * y - t01 * x) + v * zx * z
            r10 = c * t10 + sn * (t11 * z - t12 * y) + v * zy * x
            r11 = c * t11 + sn * (t12 * x - t10 * z) + v * zy * y
            r12 = c * t12 + sn * (t10 * y - t11 * x) + v * zy * z
            r20 = c * t20 + sn * (t21 * z - t22 * y) + v * zz * x
            r21 = c * t21 + sn * (t22 * x - t20 * z) + v * zz * y
            r22 = c * t22 + sn * (t20 * y - t21 * x) + v * zz * z
        else:
            ox, oy, oz = ox + zx * q[j], oy + zy * q[j], oz + zz * q[j]
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = t00, t01, t02, t10, t11, t12, \
                t20, t21, t22
        out = rotations[j]
        out[0, 0], out[0, 1], out[0, 2] = r00, r01, r02
        out[1, 0], out[1, 1], out[1, 2] = r10, r11, r12
        out[2, 0], out[2, 1], out[2, 2] = r20, r21, r22
        origins[j, 0], origins[j, 1], origins[j, 2] = ox, oy, oz
    point = scratch[3, 0]
    point[0] = ox + r00 * tip[0, 3] + r01 * tip[1, 3] + r02 * tip[2, 3]
    point[1] = oy + r10 * tip[0, 3] + r11 * tip[1, 3] + r12 * tip[2, 3]
    point[2] = oz + r20 * tip[0, 3] + r21 * tip[1, 3] + r22 * tip[2, 3]
    _mm(rotations[kind.shape[0] - 1], tip[:3, :3], scratch[4])


@_inline
def _pose_and_jacobian(chain, q, rotations, origins, axes, position, rotation, jacobian,
                       scratch, trig):
    """Tip pose and LOCAL_WORLD_ALIGNED Jacobian (6, n) of one sample, in the base frame."""
    kind = chain[0]
    _bodies(chain, q, rotations, origins, axes, scratch, trig)
    tip = scratch[3, 0]
    for a in range(3):  # element by element: a slice assignment costs tens of ns in numba
        position[a] = tip[a]
        for b in range(3):
            rotation[a, b] = scratch[4, a, b]
    for j in range(kind.shape[0]):
        z = axes[j]
        if kind[j] == REVOLUTE:
            rx, ry, rz = tip[0] - origins[j, 0], tip[1] - origins[j, 1], tip[2] - origins[j, 2]
            jacobian[0, j] = z[1] * rz - z[2] * ry
            jacobian[1, j] = z[2] * rx - z[0] * rz
            jacobian[2, j] = z[0] * ry - z[1] * rx
            jacobian[3, j], jacobian[4, j], jacobian[5, j] = z[0], z[1], z[2]
        else:
            jacobian[0, j], jacobian[1, j], jacobian[2, j] = z[0], z[1], z[2]
            jacobian[3, j] = jacobian[4, j] = jacobian[5, j] = 0.0


@_jit
def kinematics(chain, q, position, rotation, jacobian):
    """Tip positions (N, 3), rotations (N, 3, 3) and Jacobians (N, 6, n) of q (N, n)."""
    n = q.shape[1]
    rotations = np.empty((n, 3, 3))
    origins = np.empty((n, 3))
    axes = np.empty((n, 3))
    scratch = np.empty((5, 3, 3))
    trig = np.empty((n, 2))
    for k in range(q.shape[0]):
        _pose_and_jacobian(chain, q[k], rotations, origins, axes, position[k], rotation[k],
                           jacobian[k], scratch, trig)


@_jit
def _log3(r, out):
    """Rotation vector (3,) of the rotation matrix r (3, 3)."""
    cosine = min(1.0, max(-1.0, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)))
    angle = math.acos(cosine)
    vx, vy, vz = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
    if angle < 1e-4:
        scale = 0.5 * (1.0 + angle * angle / 6.0)
        out[0], out[1], out[2] = scale * vx, scale * vy, scale * vz
    elif angle < math.pi - 1e-4:
        scale = 0.5 * angle / math.sin(angle)
        out[0], out[1], out[2] = scale * vx, scale * vy, scale * vz
    else:  # near pi: the axis from the symmetric part, its sign from the skew part
        best = 0
        for i in range(1, 3):
            if r[i, i] > r[best, best]:
                best = i
        column = np.empty(3)
        for i in range(3):
            column[i] = 0.5 * (r[i, best] + r[best, i])
        column[best] = 0.5 * (r[best, best] + 1.0)
        norm = math.sqrt(column[0] ** 2 + column[1] ** 2 + column[2] ** 2)
        sign = 1.0 if column[0] * vx + column[1] * vy + column[2] * vz >= 0.0 else -1.0
        for i in range(3):
            out[i] = sign * angle * column[i] / norm


@_inline
def _task_error(task, target_position, target_rotation, position, rotation, error, relative):
    """Task error (m,) of one sample: position, then yaw or the rotation vector."""
    for i in range(3):
        error[i] = target_position[i] - position[i]
    if task == 1:  # the angle from the tip's heading to the target's, in (-pi, pi]
        tx, ty, cx, cy = target_rotation[0, 0], target_rotation[1, 0], rotation[0, 0], \
            rotation[1, 0]
        error[3] = math.atan2(ty * cx - tx * cy, tx * cx + ty * cy)
    elif task == 2:
        _mm(target_rotation, rotation.T, relative)
        _log3(relative, error[3:])


@_inline
def _normal(jacobian, normal):
    """Set normal = J J^T (m, m) and return its trace."""
    m, n = jacobian.shape
    trace = 0.0
    for a in range(m):
        for b in range(a, m):
            s = 0.0
            for c in range(n):
                s += jacobian[a, c] * jacobian[b, c]
            normal[a, b] = normal[b, a] = s
        trace += normal[a, a]
    return trace


@_inline
def _cholesky(a):
    """Factor a symmetric a (m, m) as L L^T in its lower triangle; False if not positive."""
    m = a.shape[0]
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        a[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / a[j, j]
    return True


@_inline
def _cholesky_solve(a, b):
    """Solve L L^T x = b in place of b, L the lower triangle of a (m, m) (``_cholesky``)."""
    m = a.shape[0]
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * b[k]
        b[i] = s / a[i, i]
    for i in range(m - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, m):
            s -= a[k, i] * b[k]
        b[i] = s / a[i, i]


@_inline
def _solve_spd(a, b):
    """Solve a x = b in place of b for a symmetric positive definite a (m, m) (Cholesky)."""
    _cholesky(a)
    _cholesky_solve(a, b)


@_inline
def _transposed_times(jacobian, w, out):
    """Set out (n,) = J^T w for J (m, n), w (m,)."""
    m, n = jacobian.shape
    for c in range(n):
        s = 0.0
        for a in range(m):
            s += jacobian[a, c] * w[a]
        out[c] = s


@_inline
def _minimum_norm(jacobian, rhs, damping, out, normal, work):
    """Set out (n,) = J^T (J J^T + damping I)^{-1} rhs; normal (m, m), work (m,) scratch."""
    m = jacobian.shape[0]
    _normal(jacobian, normal)
    for a in range(m):
        normal[a, a] += damping
        work[a] = rhs[a]
    _solve_spd(normal, work)
    _transposed_times(jacobian, work, out)


@_inline
def _workspace(n, m):
    """Scratch arrays of one Newton solve: bodies, pose, Jacobian, error, normal matrix."""
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(3),
            np.empty((3, 3)), np.empty((6, n)), np.empty(6), np.empty((m, m)), np.empty(m),
            np.empty((5, 3, 3)), np.empty((3, 3)), np.empty(n), np.empty((n, 2)))


@_inline
def _solve_one(chain, task, rows, target_position, target_rotation, q, tolerance,
               max_iterations, damping, jacobian, work):
    """Damped least squares of one sample from q (n,), in place; (converged, residual)."""
    rotations, origins, axes, position, rotation, full, error, normal, step, scratch, \
        relative, delta, trig = work
    n = q.shape[0]
    m = rows.shape[0]
    iteration = 0
    while True:
        _pose_and_jacobian(chain, q, rotations, origins, axes, position, rotation, full,
                           scratch, trig)
        for i in range(m):
            for c in range(n):
                jacobian[i, c] = full[rows[i], c]
        _task_error(task, target_position, target_rotation, position, rotation, error,
                    relative)
        worst = 0.0
        size = 0.0
        for i in range(m):
            worst = max(worst, abs(error[i]))
            size += error[i] * error[i]
        if worst <= tolerance:
            return True, worst
        if iteration == max_iterations:
            return False, worst
        _minimum_norm(jacobian, error[:m], damping + size, delta, normal, step)
        for c in range(n):
            q[c] += delta[c]
        iteration += 1


@_jit
def newton(chain, task, rows, target_position, target_rotation, q, tolerance, max_iterations,
           damping, jacobian, residual):
    r"""Damped least squares of every sample from its seed q (N, n), updated in place.

    Each sample iterates :math:`\Delta q = J^T (J J^T + \mu I)^{-1} e`, :math:`\mu =
    \mu_0 + |e|^2`, until its largest task error is at most ``tolerance`` or
    ``max_iterations`` steps were taken. Fills the task Jacobians (N, m, n) at the
    solutions and the final largest errors (N,); returns whether each converged (N,).
    """
    count, n = q.shape
    work = _workspace(n, rows.shape[0])
    converged = np.zeros(count, dtype=np.bool_)
    for k in range(count):
        converged[k], residual[k] = _solve_one(
            chain, task, rows, target_position[k], target_rotation[k], q[k], tolerance,
            max_iterations, damping, jacobian[k], work)
    return converged


@_inline
def _tip_motion_one(kind, origins, axes, tip, qd, qdd, vectors, out):
    """Tip acceleration (6,) of one sample from its bodies (``_bodies``); see ``tip_motion``."""
    n = kind.shape[0]
    omega, alpha, accel, previous, d, t1, t2 = (vectors[0], vectors[1], vectors[2],
                                                vectors[3], vectors[4], vectors[5], vectors[6])
    for a in range(3):
        omega[a] = alpha[a] = accel[a] = 0.0
        previous[a] = origins[0, a]
    for j in range(n + 1):
        point = tip if j == n else origins[j]
        for a in range(3):
            d[a] = point[a] - previous[a]
        _cross(alpha, d, t1)
        _cross(omega, d, t2)
        for a in range(3):
            accel[a] += t1[a]
        _cross(omega, t2, t1)
        for a in range(3):
            accel[a] += t1[a]
        if j == n:
            break
        z = axes[j]
        _cross(omega, z, t1)
        if kind[j] == REVOLUTE:
            for a in range(3):
                alpha[a] += t1[a] * qd[j] + z[a] * qdd[j]
                omega[a] += z[a] * qd[j]
        else:
            for a in range(3):
                accel[a] += 2.0 * qd[j] * t1[a] + z[a] * qdd[j]
        for a in range(3):
            previous[a] = point[a]
    for a in range(3):
        out[a], out[3 + a] = accel[a], alpha[a]


@_jit
def tip_motion(chain, q, qd, qdd, out):
    r"""Tip classical acceleration and angular acceleration (N, 6), base frame.

    The outward recursion over the bodies: with :math:`\omega_j = \omega_{j-1} + z_j
    \dot q_j` (revolute), :math:`\alpha_j = \alpha_{j-1} + \omega_{j-1} \times z_j
    \dot q_j + z_j \ddot q_j`, and for each origin :math:`a_j = a_{j-1} +
    \alpha_{j-1} \times d + \omega_{j-1} \times (\omega_{j-1} \times d)` plus, for a
    prismatic joint, :math:`2 \omega_{j-1} \times z_j \dot q_j + z_j \ddot q_j`.
    """
    kind = chain[0]
    n = kind.shape[0]
    rotations = np.empty((n, 3, 3))
    origins = np.empty((n, 3))
    axes = np.empty((n, 3))
    scratch = np.empty((5, 3, 3))
    trig = np.empty((n, 2))
    vectors = np.empty((8, 3))
    for k in range(q.shape[0]):
        _bodies(chain, q[k], rotations, origins, axes, scratch, trig)
        _tip_motion_one(kind, origins, axes, scratch[3, 0], qd[k], qdd[k], vectors, out[k])


@_inline
def _motion_in_child(r, px, py, pz, lx, ly, lz, ax, ay, az):
    """X^{-1} m = (R^T (m_lin - p x m_ang), R^T m_ang) of a spatial motion (linear, angular)."""
    ux, uy, uz = lx - (py * az - pz * ay), ly - (pz * ax - px * az), lz - (px * ay - py * ax)
    return (r[0, 0] * ux + r[1, 0] * uy + r[2, 0] * uz, r[0, 1] * ux + r[1, 1] * uy
            + r[2, 1] * uz, r[0, 2] * ux + r[1, 2] * uy + r[2, 2] * uz,
            r[0, 0] * ax + r[1, 0] * ay + r[2, 0] * az, r[0, 1] * ax + r[1, 1] * ay
            + r[2, 1] * az, r[0, 2] * ax + r[1, 2] * ay + r[2, 2] * az)


@_inline
def _inertia_times(mass, cx, cy, cz, inertia, lx, ly, lz, ax, ay, az):
    """I m = (M (m_lin - c x m_ang), I_c m_ang + c x h_lin) of a body about its origin."""
    hx = mass * (lx - (cy * az - cz * ay))
    hy = mass * (ly - (cz * ax - cx * az))
    hz = mass * (lz - (cx * ay - cy * ax))
    return (hx, hy, hz,
            inertia[0, 0] * ax + inertia[0, 1] * ay + inertia[0, 2] * az + (cy * hz - cz * hy),
            inertia[1, 0] * ax + inertia[1, 1] * ay + inertia[1, 2] * az + (cz * hx - cx * hz),
            inertia[2, 0] * ax + inertia[2, 1] * ay + inertia[2, 2] * az + (cx * hy - cy * hx))


@_inline
def _rnea_one(chain, q, qd, qdd, tau, rotations, offsets, f, gravity_tau, with_gravity, trig):
    """Joint torques (n,) of one sample; see ``rnea``. ``trig`` holds cos q, sin q (n, 2).

    With ``with_gravity``, also the torques of gravity alone (zero rates and
    accelerations) into ``gravity_tau`` (n,), in the same pass: at rest the body
    accelerations are the rotated gravity and the wrenches its weights (``f[:, 6:]``).
    """
    kind, axis, placement, shift = chain[0], chain[1], chain[2], chain[3]
    mass, com, inertia, armature, gravity = chain[4], chain[5], chain[6], chain[7], chain[10]
    n = kind.shape[0]
    vx = vy = vz = wx = wy = wz = 0.0           # the world's velocity
    ax, ay, az = -gravity[0], -gravity[1], -gravity[2]
    ux, uy, uz = ax, ay, az                     # the same at rest
    bx = by = bz = 0.0                          # and angular acceleration
    for i in range(n):
        m, sx, sy, sz = placement[i], axis[i, 0], axis[i, 1], axis[i, 2]
        qi, qd_i, qdd_i = q[i], qd[i], qdd[i]
        r = rotations[i]
        px, py, pz = shift[i, 0], shift[i, 1], shift[i, 2]
        if kind[i] == REVOLUTE:
            c, sn = trig[i, 0], trig[i, 1]
            u = 1.0 - c
            zx = m[0, 0] * sx + m[0, 1] * sy + m[0, 2] * sz
            zy = m[1, 0] * sx + m[1, 1] * sy + m[1, 2] * sz
            zz = m[2, 0] * sx + m[2, 1] * sy + m[2, 2] * sz
            for row in range(3):
                t0, t1, t2 = m[row, 0], m[row, 1], m[row, 2]
                za = zx if row == 0 else zy if row == 1 else zz
                r[row, 0] = c * t0 + sn * (t1 * sz - t2 * sy) + u * za * sx
                r[row, 1] = c * t1 + sn * (t2 * sx - t0 * sz) + u * za * sy
                r[row, 2] = c * t2 + sn * (t0 * sy - t1 * sx) + u * za * sz
        else:
            for row in range(3):
                for col in range(3):
                    r[row, col] = m[row, col]
            px += (m[0, 0] * sx + m[0, 1] * sy + m[0, 2] * sz) * qi
            py += (m[1, 0] * sx + m[1, 1] * sy + m[1, 2] * sz) * qi
            pz += (m[2, 0] * sx + m[2, 1] * sy + m[2, 2] * sz) * qi
        offsets[i, 0], offsets[i, 1], offsets[i, 2] = px, py, pz
        if with_gravity:  # at rest: no angular acceleration, a = R^T a_parent
            gx, gy, gz = (r[0, 0] * ux + r[1, 0] * uy + r[2, 0] * uz,
                          r[0, 1] * ux + r[1, 1] * uy + r[2, 1] * uz,
                          r[0, 2] * ux + r[1, 2] * uy + r[2, 2] * uz)
            ux, uy, uz = gx, gy, gz
            weight, cx, cy, cz = mass[i], com[i, 0], com[i, 1], com[i, 2]
            f[i, 6], f[i, 7], f[i, 8] = weight * gx, weight * gy, weight * gz
            f[i, 9] = cy * f[i, 8] - cz * f[i, 7]
            f[i, 10] = cz * f[i, 6] - cx * f[i, 8]
            f[i, 11] = cx * f[i, 7] - cy * f[i, 6]
        vx, vy, vz, wx, wy, wz = _motion_in_child(r, px, py, pz, vx, vy, vz, wx, wy, wz)
        ax, ay, az, bx, by, bz = _motion_in_child(r, px, py, pz, ax, ay, az, bx, by, bz)
        if kind[i] == REVOLUTE:
            wx, wy, wz = wx + sx * qd_i, wy + sy * qd_i, wz + sz * qd_i
            # v x (0, s qd) = (v_lin x s, w x s) qd
            ax += (vy * sz - vz * sy) * qd_i
            ay += (vz * sx - vx * sz) * qd_i
            az += (vx * sy - vy * sx) * qd_i
            bx += (wy * sz - wz * sy) * qd_i + sx * qdd_i
            by += (wz * sx - wx * sz) * qd_i + sy * qdd_i
            bz += (wx * sy - wy * sx) * qd_i + sz * qdd_i
        else:
            vx, vy, vz = vx + sx * qd_i, vy + sy * qd_i, vz + sz * qd_i
            # v x (s qd, 0) = (w x s qd, 0)
            ax += (wy * sz - wz * sy) * qd_i + sx * qdd_i
            ay += (wz * sx - wx * sz) * qd_i + sy * qdd_i
            az += (wx * sy - wy * sx) * qd_i + sz * qdd_i
        # the body's inertia times its acceleration (into f) and its velocity (into h)
        mi, cx, cy, cz, ic = mass[i], com[i, 0], com[i, 1], com[i, 2], inertia[i]
        fx, fy, fz, nx, ny, nz = _inertia_times(mi, cx, cy, cz, ic, ax, ay, az, bx, by, bz)
        hx, hy, hz, gx, gy, gz = _inertia_times(mi, cx, cy, cz, ic, vx, vy, vz, wx, wy, wz)
        # v x* h = (w x h_lin, w x h_ang + v_lin x h_lin)
        f[i, 0] = fx + (wy * hz - wz * hy)
        f[i, 1] = fy + (wz * hx - wx * hz)
        f[i, 2] = fz + (wx * hy - wy * hx)
        f[i, 3] = nx + (wy * gz - wz * gy) + (vy * hz - vz * hy)
        f[i, 4] = ny + (wz * gx - wx * gz) + (vz * hx - vx * hz)
        f[i, 5] = nz + (wx * gy - wy * gx) + (vx * hy - vy * hx)
    for i in range(n - 1, -1, -1):
        sx, sy, sz = axis[i, 0], axis[i, 1], axis[i, 2]
        r = rotations[i]
        px, py, pz = offsets[i, 0], offsets[i, 1], offsets[i, 2]
        for part in range(2 if with_gravity else 1):
            o = 6 * part  # element by element: slices cost more than the arithmetic here
            f0, f1, f2, f3, f4, f5 = f[i, o], f[i, o + 1], f[i, o + 2], f[i, o + 3], \
                f[i, o + 4], f[i, o + 5]
            if kind[i] == REVOLUTE:
                torque = sx * f3 + sy * f4 + sz * f5
            else:
                torque = sx * f0 + sy * f1 + sz * f2
            if part == 0:
                tau[i] = torque + armature[i] * qdd[i]
            else:
                gravity_tau[i] = torque
            if i > 0:  # X f = (R f_lin, R f_ang + p x R f_lin)
                lx = r[0, 0] * f0 + r[0, 1] * f1 + r[0, 2] * f2
                ly = r[1, 0] * f0 + r[1, 1] * f1 + r[1, 2] * f2
                lz = r[2, 0] * f0 + r[2, 1] * f1 + r[2, 2] * f2
                f[i - 1, o] += lx
                f[i - 1, o + 1] += ly
                f[i - 1, o + 2] += lz
                f[i - 1, o + 3] += (r[0, 0] * f3 + r[0, 1] * f4 + r[0, 2] * f5
                                    + py * lz - pz * ly)
                f[i - 1, o + 4] += (r[1, 0] * f3 + r[1, 1] * f4 + r[1, 2] * f5
                                    + pz * lx - px * lz)
                f[i - 1, o + 5] += (r[2, 0] * f3 + r[2, 1] * f4 + r[2, 2] * f5
                                    + px * ly - py * lx)


@_jit
def rnea(chain, q, qd, qdd, tau):
    r"""Joint torques (N, n) of q, qd, qdd (N, n) by the recursive Newton-Euler algorithm.

    Body-frame spatial vectors (linear, angular) as Pinocchio's: :math:`v_i = X_i^{-1}
    v_{i-1} + S_i \dot q_i`, :math:`a_i = X_i^{-1} a_{i-1} + S_i \ddot q_i + v_i
    \times S_i \dot q_i` from :math:`a_0 = -g`, :math:`f_i = I_i a_i + v_i \times^*
    I_i v_i`, then :math:`\tau_i = S_i^T f_i + \text{armature}_i \ddot q_i` and
    :math:`f_{i-1} \mathrel{+}= X_i f_i` inward. Scalar arithmetic: nothing is allocated
    per sample.
    """
    n = chain[0].shape[0]
    rotations = np.empty((n, 3, 3))   # each body in its parent
    offsets = np.empty((n, 3))
    f = np.empty((n, 6))
    trig = np.empty((n, 2))
    for k in range(q.shape[0]):
        for i in range(n):
            trig[i, 0], trig[i, 1] = math.cos(q[k, i]), math.sin(q[k, i])
        _rnea_one(chain, q[k], qd[k], qdd[k], tau[k], rotations, offsets, f, tau[k], False,
                  trig)


@_jit
def _symmetric_eigenvalues(a, values, scratch):
    """Eigenvalues (m,) of a symmetric a (m, m), destroyed, unordered; scratch is (3, m).

    Householder reflections bring a to tridiagonal form (diagonal d, off-diagonal e), whose
    eigenvalues the implicit QL iteration with Wilkinson shifts then finds, deflating an
    off-diagonal entry once it is below the rounding of its neighbours.
    """
    m = a.shape[0]
    d, e = values, scratch[0]
    e[:] = 0.0
    for k in range(m - 2):
        norm = 0.0
        for i in range(k + 1, m):
            norm += a[i, k] * a[i, k]
        norm = math.sqrt(norm)
        alpha = -norm if a[k + 1, k] >= 0.0 else norm
        d[k], e[k] = a[k, k], alpha
        size = norm * norm - 2.0 * alpha * a[k + 1, k] + alpha * alpha  # |x - alpha e1|^2
        if norm == 0.0 or size == 0.0:
            e[k] = a[k + 1, k]
            continue
        scale = 1.0 / math.sqrt(size)
        v, p = scratch[1, :m - k - 1], scratch[2, :m - k - 1]
        p[:] = 0.0                    # p = A22 v, then w = p - (v . p) v
        for i in range(k + 1, m):
            v[i - k - 1] = a[i, k] * scale
        v[0] -= alpha * scale
        for i in range(k + 1, m):
            for j in range(k + 1, m):
                p[i - k - 1] += a[i, j] * v[j - k - 1]
        dot = 0.0
        for i in range(m - k - 1):
            dot += v[i] * p[i]
        for i in range(m - k - 1):
            p[i] -= dot * v[i]
        for i in range(k + 1, m):     # A22 -= 2 (v w^T + w v^T)
            for j in range(k + 1, m):
                a[i, j] -= 2.0 * (v[i - k - 1] * p[j - k - 1] + p[i - k - 1] * v[j - k - 1])
    if m >= 2:
        d[m - 2], e[m - 2] = a[m - 2, m - 2], a[m - 1, m - 2]
    d[m - 1] = a[m - 1, m - 1]
    for low in range(m):
        for _ in range(60):
            high = low
            while high < m - 1 and abs(e[high]) > 2.2e-16 * (abs(d[high]) + abs(d[high + 1])):
                high += 1
            if high == low:
                break
            g = (d[low + 1] - d[low]) / (2.0 * e[low])
            r = math.sqrt(g * g + 1.0)
            g = d[high] - d[low] + e[low] / (g + (r if g >= 0.0 else -r))
            s, c, shift = 1.0, 1.0, 0.0
            i = high - 1
            while i >= low:
                f, b = s * e[i], c * e[i]
                r = math.sqrt(f * f + g * g)
                e[i + 1] = r
                if r == 0.0:
                    d[i + 1] -= shift
                    e[high] = 0.0
                    break
                s, c = f / r, g / r
                g = d[i + 1] - shift
                r = (d[i] - g) * s + 2.0 * c * b
                shift = s * r
                d[i + 1] = g + shift
                g = c * r - b
                i -= 1
            else:
                d[low] -= shift
                e[low] = g
                e[high] = 0.0


@_jit
def _measure_one(jacobian, normal, values, scratch):
    """Inverse condition number of one Jacobian (m, n); see ``inverse_condition``."""
    _normal(jacobian, normal)
    _symmetric_eigenvalues(normal, values, scratch)
    low, high = values.min(), values.max()
    return math.sqrt(max(low, 0.0) / high) if high > 0.0 else 0.0


@_inline
def _clearly_regular(jacobian, normal, threshold):
    """Whether J's inverse condition number is above ``threshold``, shown cheaply, or False.

    The largest eigenvalue of J J^T is at most its trace, so a Cholesky factorization of
    J J^T - threshold^2 trace I that succeeds shows the smallest above threshold^2 times
    the largest. False leaves the question to the exact measure.
    """
    m = jacobian.shape[0]
    trace = _normal(jacobian, normal)
    if not trace > 0.0:
        return False
    for a in range(m):
        normal[a, a] -= threshold * threshold * trace
    return _cholesky(normal)


@_jit
def inverse_condition(jacobian, out):
    """Inverse condition numbers (N,) of Jacobians (N, m, n), m <= n: sqrt(min/max eig(J J^T)).

    Relative accuracy of about 1e-12 where the measure is above 1e-4, about 1e-8 absolute
    next to zero (the square root of the rounding of the squared singular values): far
    below any singularity threshold.
    """
    count, m, _ = jacobian.shape
    normal, values, scratch = np.empty((m, m)), np.empty(m), np.empty((3, m))
    for k in range(count):
        out[k] = _measure_one(jacobian[k], normal, values, scratch)


@_inline
def _factor_task(jacobian, factor, pivots):
    """Factor a full-rank task Jacobian J (m, n) for ``_solve_factored``.

    Square J: LU with partial pivoting into ``factor`` (m, m) (the multipliers below the
    diagonal) and ``pivots`` (m,); m < n: the Cholesky factor of J J^T.
    """
    m, n = jacobian.shape
    if m < n:
        _normal(jacobian, factor)
        _cholesky(factor)
        return
    for i in range(m):
        for c in range(m):
            factor[i, c] = jacobian[i, c]
    for c in range(m):
        pivot = c
        for i in range(c + 1, m):
            if abs(factor[i, c]) > abs(factor[pivot, c]):
                pivot = i
        pivots[c] = pivot
        if pivot != c:
            for j in range(c, m):
                factor[c, j], factor[pivot, j] = factor[pivot, j], factor[c, j]
        for i in range(c + 1, m):
            multiplier = factor[i, c] / factor[c, c]
            for j in range(c + 1, m):
                factor[i, j] -= multiplier * factor[c, j]
            factor[i, c] = multiplier


@_inline
def _solve_factored(jacobian, factor, pivots, rhs, out, work):
    """Minimum-norm solution (n,) of J x = rhs from ``_factor_task``; work (m,) is scratch.

    Square J: the pivoted forward and back substitutions; m < n: :math:`J^T (J J^T)^{-1}
    rhs`.
    """
    m, n = jacobian.shape
    for i in range(m):
        work[i] = rhs[i]
    if m < n:
        _cholesky_solve(factor, work)
        _transposed_times(jacobian, work, out)
        return
    for c in range(m):
        pivot = pivots[c]
        if pivot != c:
            work[c], work[pivot] = work[pivot], work[c]
        for i in range(c + 1, m):
            work[i] -= factor[i, c] * work[c]
    for i in range(m - 1, -1, -1):
        s = work[i]
        for j in range(i + 1, m):
            s -= factor[i, j] * out[j]
        out[i] = s / factor[i, i]


@_inline
def _derivative_workspace(n, m):
    """Scratch arrays of ``_derivatives_one``."""
    return (np.empty((m, m)), np.empty(m), np.empty(m), np.empty(m), np.empty(6), np.zeros(n),
            np.empty((8, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 12)),
            np.empty((3, m)), np.empty((m, m)), np.empty(m, dtype=np.int64))


@_inline
def _derivatives_one(chain, rows, q, jacobian, origins, axes, tip, trig, velocity, acceleration,
                     qd, qdd, tau, gravity, threshold, work):
    """Rates, accelerations, torques of one sample from its bodies; returns its measure.

    The measure is +inf where it is clearly above ``threshold`` (``_clearly_regular``),
    else the inverse condition number.
    """
    normal, scratch, values, rhs, drift, zero, vectors, links, offsets, forces, spare, factor, \
        pivots = work
    m = jacobian.shape[0]
    measure = math.inf
    if not _clearly_regular(jacobian, normal, threshold):
        measure = _measure_one(jacobian, normal, values, spare)
    _factor_task(jacobian, factor, pivots)
    _solve_factored(jacobian, factor, pivots, velocity, qd, scratch)
    _tip_motion_one(chain[0], origins, axes, tip, qd, zero, vectors, drift)
    for i in range(m):
        rhs[i] = acceleration[i] - drift[rows[i]]
    _solve_factored(jacobian, factor, pivots, rhs, qdd, scratch)
    _rnea_one(chain, q, qd, qdd, tau, links, offsets, forces, gravity, True, trig)
    return measure


@_inline
def _task_rates(rows, linear, angular, k, order, out):
    """Set out (m,) to the task rows of sample k's linear and angular motion of one order."""
    for i in range(rows.shape[0]):
        r = rows[i]
        out[i] = linear[k, r] if r < 3 else angular[k, order, r - 3]


@_inline
def _wrap(q, low, high):
    """Shift each angle outside [low, high] by turns of 2 pi inside, where that fits.

    The lowest shift to at least ``low``, kept if it is at most ``high`` (``low``,
    ``high`` are -inf, inf for prismatic joints, which never move).
    """
    for c in range(q.shape[0]):
        if q[c] < low[c] or q[c] > high[c]:
            shifted = q[c] + math.ceil((low[c] - q[c]) / (2.0 * math.pi)) * 2.0 * math.pi
            if shifted <= high[c]:
                q[c] = shifted


@_jit
def path_motion(chain, task, rows, target_position, target_rotation, velocity, acceleration,
                angular, t, start, solve_start, low, high, tolerance, max_iterations, damping,
                threshold, branch, low_checked, high_checked, q, qd, qdd, tau, gravity, measure,
                jerk):
    r"""IK along a path from the start solution, with each sample's ``_derivatives_one``.

    The targets are the positions (N, 3) and rotations (N, 3, 3); the task rows ``rows``
    of the velocities and accelerations (N, 3) and the angular motion (N, 3, 3) (sample,
    order, axis) give the task rates. With ``solve_start`` the first sample is solved
    from ``start`` (n,) and then ``_wrap``-ped into [low, high]; else ``start`` is its
    solution. Each later sample starts from the second-order Taylor step of the one
    before, :math:`q + \dot q \Delta t + \ddot q \Delta t^2 / 2` (its rates and
    accelerations are known by then), which keeps the branch and leaves one Newton step
    at 1 kHz; after a sample whose rates are not finite (singular) the seed is the
    linear extrapolation of the two before. Fills q, qd, qdd, tau, gravity (N, n) and
    measure (N,): the inverse condition number of each sample where it is not clearly
    above ``threshold``, +inf where it is; then the checks of a joint motion: the jerk
    (N, n) (``derivative``, zero under 3 samples), the first branch flip (``first_flip``
    with ``branch`` = (tolerance, relative, max_step)) and whether a position leaves
    [low_checked, high_checked].

    Returns:
        (failed, singular, flip, out): failed is -1, or the index of the first sample that
        did not converge (the outputs are then incomplete, the checks not made: flip -1,
        out False); its largest task error is in ``measure[failed]``. singular: the first
        sample (before ``failed``) whose measure is under ``threshold``, or -1; flip: k n
        + j of the first flip, or -1; out: whether a position is outside.
    """
    count, n = q.shape
    m = rows.shape[0]
    work = _workspace(n, m)
    origins, axes, tip, trig = work[1], work[2], work[9][3, 0], work[12]
    more = _derivative_workspace(n, m)
    jacobian = np.empty((m, n))
    rate, rate2 = np.empty(m), np.empty(m)
    singular = -1
    for k in range(count):
        if k == 0:
            for c in range(n):
                q[0, c] = start[c]
            if solve_start:
                ok, worst = _solve_one(chain, task, rows, target_position[0], target_rotation[0],
                                       q[0], tolerance, max_iterations, damping, jacobian, work)
                if not ok:
                    measure[0] = worst
                    return 0, -1, -1, False
                _wrap(q[0], low, high)
        else:
            dt = t[k] - t[k - 1]
            regular = True
            for c in range(n):
                q[k, c] = q[k - 1, c] + dt * (qd[k - 1, c] + 0.5 * dt * qdd[k - 1, c])
                regular = regular and math.isfinite(q[k, c])
            if not regular:
                ratio = dt / (t[k - 1] - t[k - 2]) if k >= 2 else 0.0
                for c in range(n):
                    q[k, c] = q[k - 1, c] + ratio * (q[k - 1, c] - q[max(k - 2, 0), c])
        ok, worst = _solve_one(chain, task, rows, target_position[k], target_rotation[k], q[k],
                               tolerance, max_iterations, damping, jacobian, work)
        if not ok:
            measure[k] = worst
            return k, singular, -1, False
        _task_rates(rows, velocity, angular, k, 0, rate)
        _task_rates(rows, acceleration, angular, k, 1, rate2)
        measure[k] = _derivatives_one(chain, rows, q[k], jacobian, origins, axes, tip, trig,
                                      rate, rate2, qd[k], qdd[k], tau[k], gravity[k],
                                      threshold, more)
        if singular < 0 and measure[k] < threshold:
            singular = k
    if count >= 3:
        sample_kernels.derivative(t, qdd, jerk)
    else:
        for k in range(count):
            for c in range(n):
                jerk[k, c] = 0.0
    flip = -1
    if count >= 2:
        flip = sample_kernels.first_flip(t, q, qd, qdd, branch[0], branch[1], branch[2],
                                         np.empty(2))
    return -1, singular, flip, sample_kernels.outside(q, low_checked, high_checked)


def warm_up(chain: tuple) -> None:
    """Compile, or load from the cache, every kernel (one compilation serves every chain)."""
    n = len(chain[0])
    q = frozen(np.zeros((1, n)))
    kinematics(chain, q, np.empty((1, 3)), np.empty((1, 3, 3)), np.empty((1, 6, n)))
    rows = frozen(np.arange(3), np.int64)  # the task is a value: one compilation serves all
    newton(chain, 0, rows, frozen(np.zeros((1, 3))), frozen(np.eye(3)[None]), np.zeros((1, n)),
           1e-11, 0, 1e-10, np.empty((1, 3, n)), np.empty(1))
    two, three = frozen(np.zeros((2, 3))), frozen(np.stack([np.eye(3)] * 2))
    bound = frozen(np.zeros(n))
    path_motion(chain, 0, rows, two, three, two, two, frozen(np.zeros((2, 3, 3))),
                frozen(np.arange(2.0)), bound, False, bound, bound, 1e-11, 0, 1e-10, 0.01,
                frozen(np.ones(3)), bound, bound, *(np.empty((2, n)) for _ in range(5)),
                np.empty(2), np.empty((2, n)))
    tip_motion(chain, q, q, q, np.empty((1, 6)))
    rnea(chain, q, q, q, np.empty((1, n)))
    inverse_condition(frozen(np.ones((1, 3, n))), np.empty(1))
