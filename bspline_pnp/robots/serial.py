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

r"""Serial robots from URDF through Pinocchio: numerical IK seeded along the path.

Pinocchio reads the URDF and reduces the model; the kinematics, the IK iterations, the
joint derivatives and the inverse dynamics of a path then run in compiled kernels fed by
that model's parameters (``serial_kernels``, equal to Pinocchio's to rounding); the
simulator's forward dynamics and the energy stay with Pinocchio.

The chain runs from ``base_frame`` to ``tip_frame``; joints not named in the
configuration are locked at zero. The task the IK solves depends on the number n of
moving joints (the documented rule, overridable with ``task``):

* n = 3: ``position`` (x, y, z of the tip);
* n = 4 or 5: ``position_yaw`` (x, y, z and the yaw of the tip about the base z
  axis; meant for SCARA-like chains whose tool axis stays vertical);
* n >= 6: ``pose`` (position and full orientation). With n > 6 the redundancy is
  resolved by minimum-norm steps from the previous sample, so the arm stays close
  to its seed, and the joint velocity is the minimum-norm one (pseudo-inverse).

Inverse kinematics is damped least squares, :math:`\Delta q = J^T (J J^T +
\mu I)^{-1} e` with :math:`\mu = \mu_0 + |e|^2` (quadratic convergence at the
solution), seeded along the path by a second-order predictor from the previous
sample, so that the solution stays on one branch. Revolute angles are wrapped by
multiples of 2 pi into their limits. Where the seeded solution leaves the position
limits, other branches are searched: the IK is solved from a fixed set of seeds spread
over the limits, and the in-limit solutions are tried in order of their distance from the
seed (for a path: the first whose whole path stays inside the limits), so that an
in-limit solution is found whenever one exists. Velocities are
:math:`\dot q = J^+ \dot x`, accelerations :math:`\ddot q = J^+(\ddot x - \dot J
\dot q)` (Pinocchio's classical frame acceleration at zero joint acceleration gives
:math:`\dot J \dot q`), jerk the second-order finite difference of those exact
accelerations over the samples. The singularity measure is the inverse condition
number of the task Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from bspline_pnp.common.errors import ConfigurationError, IKConvergenceError, \
    InvalidRequestError, SingularityError
from bspline_pnp.robots import serial_kernels
from bspline_pnp.robots.model import BRANCH_CHECK, CartesianTrajectory, check_branch, \
    JointLimits, JointMotion, Robot
import numpy as np
import pinocchio as pin


TASKS = {'position': 3, 'position_yaw': 4, 'pose': 6}
#: Seeds spread over the joint limits that the branch search solves from.
BRANCH_SEEDS = 32


@dataclass(frozen=True)
class IKSettings:
    """Settings of the numerical inverse kinematics.

    Attributes:
        tolerance: Largest accepted task error [m, rad].
        max_iterations: Iterations per sample before giving up.
        damping: mu_0 of the damped least squares [m^2].
    """

    tolerance: float = 1e-11
    max_iterations: int = 100
    damping: float = 1e-10


def default_task(n: int) -> str:
    """Return the task a chain of n moving joints follows (the rule of the module docs)."""
    if n < 3:
        raise InvalidRequestError('number of joints', n, '[3, inf)')
    if n == 3:
        return 'position'
    return 'position_yaw' if n < 6 else 'pose'


def _distinct(rows: np.ndarray, tolerance: float = 1e-6) -> np.ndarray:
    """Rows (K, n) without near-duplicates, in their order."""
    kept = []
    for row in rows:
        if all(np.max(np.abs(row - other)) > tolerance for other in kept):
            kept.append(row)
    return np.array(kept).reshape(-1, rows.shape[1])


class SerialRobot(Robot):
    """A serial chain from a URDF file. Task rows of :meth:`jacobian`: see the module docs."""

    def __init__(self, name: str, urdf: str, base_frame: str, tip_frame: str,
                 joints: Sequence[str], limits: JointLimits, singularity_threshold: float,
                 task: Optional[str] = None, home: Optional[Sequence[float]] = None,
                 tool_rotation: Optional[np.ndarray] = None, ik: IKSettings = IKSettings(),
                 locked: Sequence[str] = (), source: Optional[str] = None):
        """Load the URDF, lock the joints not named and check the frames.

        Every moving joint between the base and the tip must be named in ``joints`` or
        in ``locked``; ``source`` (the configuration file) is named in errors.
        """
        self.name = name
        self.urdf = urdf
        self.base_frame = base_frame
        self.tip_frame = tip_frame
        self.limits = limits
        self.singularity_threshold = singularity_threshold
        self.ik = ik
        try:
            full = pin.buildModelFromUrdf(urdf)
        except (ValueError, RuntimeError) as error:
            raise ConfigurationError(urdf, 'urdf', urdf, f'a readable URDF file ({error})') \
                from None
        unknown = [j for j in joints if not full.existJointName(j)]
        if unknown:
            names = list(full.names[1:])
            raise ConfigurationError(urdf, 'joints', unknown, f'joints of the URDF: {names}')
        source = source or urdf
        if full.existFrame(tip_frame):
            chain = [full.names[i] for i in full.supports[full.frames[
                full.getFrameId(tip_frame)].parentJoint] if i > 0]
            missing = [n for n in chain if n not in joints and n not in locked]
            if missing:
                raise ConfigurationError(source, 'joints', list(joints),
                                         f'every joint of the chain {chain} (or list it under '
                                         f'locked); missing: {missing}')
        locked = [full.getJointId(n) for n in full.names[1:] if n not in joints]
        self.model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
        self.data = self.model.createData()
        order = [self.model.names[i] for i in range(1, self.model.njoints)]
        if list(joints) != order or self.model.nq != len(joints):
            raise ConfigurationError(urdf, 'joints', list(joints),
                                     f'one-DOF joints in chain order: {order}')
        if tuple(joints) != limits.names:
            raise ConfigurationError(urdf, 'limits', list(limits.names), f'limits of {joints}')
        for frame in (base_frame, tip_frame):
            if not self.model.existFrame(frame):
                names = [f.name for f in self.model.frames]
                raise ConfigurationError(urdf, 'frame', frame, f'frames of the URDF: {names}')
        self._tip_id = self.model.getFrameId(tip_frame)
        base = self.model.getFrameId(base_frame)
        n = self.model.nq
        self.task = default_task(n) if task is None else task
        if self.task not in TASKS or TASKS[self.task] > n:
            raise ConfigurationError(urdf, 'task', self.task,
                                     f'one of {list(TASKS)} with at most {n} task rows')
        self._rows = {'position': [0, 1, 2], 'position_yaw': [0, 1, 2, 5],
                      'pose': [0, 1, 2, 3, 4, 5]}[self.task]
        self.yaw_axis = self.task != 'position'
        q0 = pin.neutral(self.model)
        pin.framesForwardKinematics(self.model, self.data, q0)
        self._base = self.data.oMf[base].copy()
        pin.framesForwardKinematics(self.model, self.data, q0 + 0.1)
        if not np.allclose(self.data.oMf[base].homogeneous, self._base.homogeneous):
            raise ConfigurationError(urdf, 'base_frame', base_frame,
                                     'a frame fixed to the world (upstream of every joint)')
        try:
            self._chain = tuple(serial_kernels.chain_of(self.model, self._tip_id, self._base))
        except ValueError as error:
            raise ConfigurationError(source, 'joints', list(joints), str(error)) from None
        self._task_code = serial_kernels.TASK_CODES[self.task]
        self._row_index = serial_kernels.frozen(self._rows, np.int64)
        self.tool_rotation = np.eye(3) if tool_rotation is None else np.asarray(tool_rotation)
        self.home = np.zeros(n) if home is None else np.asarray(home, dtype=float)
        self._revolute = np.array([
            self.model.joints[i].shortname().startswith(('JointModelR', 'JointModelRevolute'))
            for i in range(1, self.model.njoints)])
        bounds = limits.array('position')
        finite = np.where(np.isfinite(bounds), bounds, np.array([-math.pi, math.pi]))
        rng = np.random.default_rng(0)
        self._branch_seeds = finite[:, 0] + rng.random((BRANCH_SEEDS, n)) * (
            finite[:, 1] - finite[:, 0])
        # The bounds path_motion wraps revolute angles into (prismatic joints never move).
        self._wrap_bounds = tuple(serial_kernels.frozen(np.where(self._revolute, b, fill))
                                  for b, fill in zip(bounds.T, (-np.inf, np.inf)))

    # Branches ---------------------------------------------------------------------------

    def wrap_into_limits(self, q: np.ndarray) -> np.ndarray:
        """Shift revolute angles (N, n) by multiples of 2 pi into their position limits.

        An angle already inside stays; one outside moves to the inside representative
        nearest to it, where there is one.
        """
        q = np.array(q, dtype=float)
        bounds = self.limits.array('position')
        for j in np.nonzero(self._revolute)[0]:
            lo, hi = bounds[j]
            column = q[..., j]
            outside = (column < lo) | (column > hi)
            if not np.any(outside):
                continue
            turns = np.ceil((lo - column) / (2.0 * math.pi))  # the lowest shift to >= lo
            shifted = column + turns * 2.0 * math.pi
            q[..., j] = np.where(outside & (shifted <= hi), shifted, column)
        return q

    def within_limits(self, q: np.ndarray) -> np.ndarray:
        """Whether each row (N, n) lies inside every position limit, shape (N,)."""
        low, high = self.limits.checked_bounds('position', 1e-9)
        return np.all((q >= low) & (q <= high), axis=-1)

    def branches(self, position: np.ndarray, rotation: np.ndarray,
                 preferred: np.ndarray) -> np.ndarray:
        """In-limit IK solutions (K, n) of one pose, nearest to ``preferred`` first."""
        seeds = np.vstack([preferred[None], self._branch_seeds])
        q, _, converged = self._newton(np.repeat(position[None], len(seeds), 0),
                                       np.repeat(rotation[None], len(seeds), 0), seeds, None,
                                       strict=False)
        q = self.wrap_into_limits(q[converged])
        q = q[self.within_limits(q)]
        order = np.argsort(np.max(np.abs(q - preferred), axis=1), kind='stable')
        return _distinct(q[order])

    # Kinematics -------------------------------------------------------------------------

    def _evaluate(self, q: np.ndarray):
        """Tip positions (N, 3), rotations (N, 3, 3) and task Jacobians (N, m, n), base frame."""
        q = serial_kernels.frozen(q)
        count = len(q)
        position, rotation = np.empty((count, 3)), np.empty((count, 3, 3))
        jac = np.empty((count, 6, self.model.nv))
        serial_kernels.kinematics(self._chain, q, position, rotation, jac)
        return position, rotation, jac[:, self._rows]

    def forward_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (N, 3) [m] and orientation (N, 3, 3) in the base frame."""
        position, rotation, _ = self._evaluate(np.atleast_2d(np.asarray(q, dtype=float)))
        return position, rotation

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian in the base frame, shape (N, m, n) (rows x, y, z[, yaw | wx, wy, wz])."""
        return self._evaluate(np.atleast_2d(np.asarray(q, dtype=float)))[2]

    def _newton(self, position: np.ndarray, rotation: np.ndarray, q: np.ndarray,
                t: Optional[np.ndarray], strict: bool = True):
        """Damped least squares from the seeds q (N, n) for all samples at once.

        Returns the solutions (N, n) and their task Jacobians (N, m, n); with ``strict``
        off also whether each converged (N,) instead of raising IKConvergenceError.
        """
        q = np.array(q, dtype=float)
        count = len(q)
        jac = np.empty((count, len(self._rows), self.model.nv))
        residual = np.empty(count)
        converged = serial_kernels.newton(
            self._chain, self._task_code, self._row_index, serial_kernels.frozen(position),
            serial_kernels.frozen(rotation), q, self.ik.tolerance, self.ik.max_iterations,
            self.ik.damping, jac, residual)
        if not strict:
            return q, jac, converged
        if not np.all(converged):
            worst = int(np.argmax(np.where(converged, -np.inf, residual)))
            raise IKConvergenceError(float(residual[worst]), self.ik.tolerance,
                                     self.ik.max_iterations,
                                     None if t is None else float(t[worst]), position[worst])
        return q, jac

    def inverse_kinematics(self, position: np.ndarray, rotation: np.ndarray,
                           t: Optional[np.ndarray] = None,
                           seed: Optional[np.ndarray] = None) -> np.ndarray:
        """Joint positions (N, n) for independent tip poses, each solved from the seed.

        A solution outside the position limits is replaced by the in-limit branch nearest
        to the seed where there is one (see the module docs).
        """
        position = np.atleast_2d(np.asarray(position, dtype=float))
        rotation = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
        start = self.home if seed is None else np.asarray(seed, dtype=float)
        q, jac, converged = self._newton(position, rotation,
                                         np.tile(start, (len(position), 1)), t, strict=False)
        q = self.wrap_into_limits(q)
        for k in np.nonzero(~(converged & self.within_limits(q)))[0]:
            branches = self.branches(position[k], rotation[k], start)
            if len(branches):
                q[k] = branches[0]
                converged[k] = True
        if not np.all(converged):  # no branch at all: the error of the seeded solve
            self._newton(position[~converged], rotation[~converged],
                         np.tile(start, (int(np.sum(~converged)), 1)),
                         None if t is None else t[~converged])
        jac = self.jacobian(q)
        self._check_singularity(jac, t)
        return q

    def _path_motion(self, trajectory: CartesianTrajectory, rotation: np.ndarray):
        """IK along a path from its seed (the robot's state), or from home with a branch search.

        A given seed is the branch the robot is on: the path starts there, whatever
        follows (the limit check names a sample that leaves the limits). From home, the
        path is kept if it stays inside the position limits; otherwise each in-limit
        solution of the start pose (nearest to home first) is followed along the path, and
        the first that stays inside is returned (the one from home if none does).

        Returns:
            What ``_follow`` returns for the path followed.
        """
        seed = trajectory.seed
        preferred = self.home if seed is None else np.asarray(seed, dtype=float)
        motion = self._follow(trajectory, rotation, preferred, solve_start=True)
        if seed is not None or not motion[-1]:
            return motion  # a robot's own branch (its state) is never left
        first = motion[0][0]
        for start in self.branches(trajectory.position[0], rotation[0], preferred):
            if np.max(np.abs(start - first)) <= 1e-6:
                continue
            try:
                other = self._follow(trajectory, rotation, start, solve_start=False)
            except IKConvergenceError:
                continue
            if not other[-1]:
                return other
        return motion

    def _follow(self, trajectory: CartesianTrajectory, rotation: np.ndarray, start: np.ndarray,
                solve_start: bool):
        """IK along a path from the start solution, and the derivatives of its samples.

        With ``solve_start``, ``start`` is a seed: the first sample is solved from it and
        its angles wrapped into the limits (``wrap_into_limits``) before the path is
        followed. Each later sample starts from the Taylor step of the one before, which
        keeps the branch (``serial_kernels.path_motion``, which also makes the checks of
        ``motion_and_torques``).

        Returns:
            q, qd, qdd, torques, gravity torques, jerk (N, n), the singularity measure (N,)
            (+inf where clearly above the threshold), the first singular sample (or -1),
            the first branch flip (k n + j, or -1) and whether a position leaves the limits.

        Raises:
            SingularityError: A sample before the first that did not converge is singular.
            IKConvergenceError: A sample did not converge.
        """
        t = trajectory.t
        count = len(t)
        n = self.model.nq
        q, qd, qdd, tau, gravity, jerk = (np.empty((count, n)) for _ in range(6))
        measure = np.full(count, np.inf)
        frozen = serial_kernels.frozen
        position = frozen(trajectory.position)
        failed, singular, flip, out = serial_kernels.path_motion(
            self._chain, self._task_code, self._row_index, position, frozen(rotation),
            frozen(trajectory.velocity), frozen(trajectory.acceleration),
            frozen(trajectory.angular), frozen(t), frozen(start), solve_start,
            *self._wrap_bounds, self.ik.tolerance, self.ik.max_iterations, self.ik.damping,
            float(self.singularity_threshold), BRANCH_CHECK,
            *self.limits.checked_bounds('position', 1e-9), q, qd, qdd, tau, gravity, measure,
            jerk)
        if failed >= 0:
            residual, measure[failed:] = float(measure[failed]), np.inf
            self._check_measure(measure, t)
            raise IKConvergenceError(residual, self.ik.tolerance, self.ik.max_iterations,
                                     float(t[failed]), position[failed])
        return q, qd, qdd, tau, gravity, jerk, measure, singular, flip, out

    def singularity(self, q: np.ndarray) -> np.ndarray:
        """Inverse condition number of the task Jacobian, shape (N,), in [0, 1]."""
        return self._measure(self.jacobian(q))

    @staticmethod
    def _measure(jac: np.ndarray) -> np.ndarray:
        """Smallest over largest singular value of each task Jacobian (N, m, n)."""
        measure = np.empty(len(jac))
        serial_kernels.inverse_condition(serial_kernels.frozen(jac), measure)
        return measure

    def _check_singularity(self, jac: np.ndarray, t: Optional[np.ndarray]) -> None:
        self._check_measure(self._measure(jac), t)

    def _check_measure(self, measure: np.ndarray, t: Optional[np.ndarray]) -> None:
        """Raise SingularityError at the first sample whose measure is under the threshold."""
        bad = measure < self.singularity_threshold
        if np.any(bad):
            k = int(np.argmax(bad))
            raise SingularityError(float(measure[k]), self.singularity_threshold,
                                   'task Jacobian', None if t is None else float(t[k]))

    def task_rotations(self, trajectory: CartesianTrajectory) -> np.ndarray:
        """Target orientations: the trajectory's, times the tool rotation for yaw targets."""
        if self.task == 'pose' and not trajectory.full_orientation:
            return trajectory.rotation @ self.tool_rotation
        return trajectory.rotation

    def joint_motion(self, trajectory: CartesianTrajectory) -> JointMotion:
        """Joint motion: IK along the path, then Jacobian-based derivatives for all samples."""
        return self.motion_and_torques(trajectory)[0]

    def motion_and_torques(self, trajectory: CartesianTrajectory
                           ) -> tuple[JointMotion, np.ndarray, np.ndarray]:
        """Joint motion, feed-forward torques and their gravity part, in compiled kernels.

        IK along the path, then per sample the joint rates and accelerations from the
        task Jacobian, the torques and the singularity measure (``_path_motion``).

        Raises:
            RobotError: Unreachable, singular, branch flip or IK failure.
        """
        t = trajectory.t
        q, qd, qdd, tau, gravity, jerk, measure, singular, flip, _ = self._path_motion(
            trajectory, self.task_rotations(trajectory))
        if singular >= 0:
            self._check_measure(measure, t)
        check_branch(self.joint_names, t, q, qd, qdd, flip)
        return JointMotion(t, q, qd, qdd, jerk), tau, gravity

    # Dynamics ---------------------------------------------------------------------------

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques (N, n) by the compiled RNEA (Pinocchio's, see ``serial_kernels``)."""
        q, qd, qdd = (serial_kernels.frozen(np.atleast_2d(x)) for x in (q, qd, qdd))
        tau = np.empty(q.shape)
        serial_kernels.rnea(self._chain, q, qd, qdd, tau)
        return tau

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Return the holding torques (N, n)."""
        zero = np.zeros(np.shape(np.atleast_2d(q)))
        return self.inverse_dynamics(q, zero, zero)

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations (n,) by Pinocchio's ABA."""
        return np.array(pin.aba(self.model, self.data, np.asarray(q, float),
                                np.asarray(qd, float), np.asarray(tau, float)))

    def tip_acceleration(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Tool-point acceleration (3,) [m/s^2] in the base frame."""
        out = np.empty((1, 6))
        serial_kernels.tip_motion(self._chain, *(serial_kernels.frozen(x).reshape(1, -1)
                                                 for x in (q, qd, qdd)), out)
        return out[0, :3]

    def warm_up(self) -> None:
        """Compile, or load from the cache, the chain's kernels."""
        serial_kernels.warm_up(self._chain)

    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Kinetic plus potential energy [J]."""
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        kinetic = pin.computeKineticEnergy(self.model, self.data, q, qd)
        return float(kinetic + pin.computePotentialEnergy(self.model, self.data, q))
