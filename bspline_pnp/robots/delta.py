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

r"""The Delta robot: three actuated proximal arms with parallelogram forearms, optional z axis.

Geometry (base frame at the centre of the base plate, z up, the platform below). Arm i
(i = 0, 1, 2) sits at azimuth :math:`\varphi_i = 2\pi i/3`, unit radial vector
:math:`\rho_i`. Its motor axis is tangent to the base circle of radius R; the arm
angle :math:`\theta_i` is positive downwards, zero for a horizontal arm. Elbow
:math:`E_i = R\rho_i + L(\cos\theta_i\,\rho_i - \sin\theta_i\,\hat z)`; the forearm
:math:`s_i = P + r\rho_i - E_i` joins it to the platform point P with
:math:`|s_i| = l`.

* Inverse kinematics: :math:`|s_i|^2 = l^2` is :math:`A\cos\theta + B\sin\theta = C`
  per arm, solved in closed form on the elbow-out branch.
* Forward kinematics: P is the lower intersection of the three spheres of radius l
  about :math:`E_i - r\rho_i`.
* Velocities: differentiating :math:`|s_i|^2 = l^2` gives
  :math:`s_i\cdot\dot P = (s_i\cdot E_i')\,\dot\theta_i`, so the forward Jacobian is
  :math:`J = S^{-1}D`, S the matrix of rows :math:`s_i`, D = diag(:math:`s_i\cdot E_i'`).
  The second and third derivatives of the constraint give the joint acceleration
  (with the :math:`\dot J\dot q` terms) and jerk exactly.
* Singularity measure: the smaller of :math:`\min_i |s_i\cdot E_i'|/(lL)` (an arm
  and its forearm in line: D singular) and :math:`|\det S|/l^3` (forearms coplanar:
  S singular); 1 is far from both, 0 is singular.

Dynamics. A Pinocchio model holds the moving bodies as an open tree: three revolute
arms (arm, reflected motor inertia, and the elbow share of the forearm mass lumped at
the elbow), and the platform on a 3-D translation joint (platform, payload and the
platform share of the forearm mass), with the tool on a revolute z joint. The
forearms are treated as massless links apart from these two lumps (the usual model
of Delta dynamics, e.g. Codourey 1998). The closed chain couples the tree through
:math:`\dot x = J_c \dot q` with :math:`J_c = [I; J; 1]` (arms, platform, tool), so
by virtual work :math:`\tau = J_c^T\,\mathrm{RNEA}(x, \dot x, \ddot x)` and the
reduced mass matrix is :math:`J_c^T M J_c`. Inverse dynamics for many samples uses
the closed form of that tree (fixed-axis arms, a translating point mass, a tool
rotating about z), which tests check against Pinocchio's RNEA; forward dynamics and
energy use Pinocchio directly.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

from bspline_pnp.common.errors import InvalidRequestError, SingularityError, UnreachableError
from bspline_pnp.motion.ppoly import readonly
from bspline_pnp.robots import sample_kernels
from bspline_pnp.robots.model import BRANCH_CHECK, cartesian_trajectory, CartesianTrajectory, \
    check_branch, compiled_bounds, JointLimits, JointMotion, JointSamples, Robot, rotation_z
import numpy as np
import pinocchio as pin


GRAVITY = 9.81
AZIMUTHS = np.array([0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0])


@dataclass(frozen=True)
class DeltaGeometry:
    """Dimensions of a Delta robot [m].

    Attributes:
        base_radius: R, motor axes from the centre.
        platform_radius: r, forearm joints on the platform from its centre.
        upper_arm: L, motor axis to elbow.
        forearm: l, elbow to platform (parallelogram length).
        tool_offset: Tool centre point below the platform centre [m].
    """

    base_radius: float
    platform_radius: float
    upper_arm: float
    forearm: float
    tool_offset: float = 0.0


@dataclass(frozen=True)
class DeltaInertia:
    """Masses [kg] and inertias [kg m^2] of a Delta robot.

    Attributes:
        upper_arm_mass: Mass of one proximal arm.
        upper_arm_com: Distance of its centre of mass from the motor axis [m].
        motor_inertia: Rotor and gearbox inertia reflected to the arm axis.
        forearm_mass: Mass of one forearm pair (both rods and their joints).
        elbow_fraction: Share of the forearm mass lumped at the elbow (the rest at the platform).
        platform_mass: Travelling platform with its tool flange.
        payload_mass: Carried part and gripper.
        tool_inertia: Inertia of the rotating tool, payload and z-axis drive about z.
    """

    upper_arm_mass: float
    upper_arm_com: float
    motor_inertia: float
    forearm_mass: float
    elbow_fraction: float
    platform_mass: float
    payload_mass: float
    tool_inertia: float


class DeltaRobot(Robot):
    """A Delta robot with analytic kinematics and closed-chain dynamics.

    Task rows of :meth:`jacobian`: x, y, z of the tool point, then yaw for a 4-axis robot.
    """

    def __init__(self, name: str, geometry: DeltaGeometry, inertia: DeltaInertia,
                 limits: JointLimits, singularity_threshold: float, yaw_axis: bool = True,
                 base_frame: str = 'base_link', tip_frame: str = 'tool0',
                 home: Optional[np.ndarray] = None):
        """Wire up the geometry and build the Pinocchio model."""
        self.name = name
        self.geometry = geometry
        self.inertia = inertia
        self.limits = limits
        self.singularity_threshold = singularity_threshold
        self.yaw_axis = yaw_axis
        self.base_frame = base_frame
        self.tip_frame = tip_frame
        n = 4 if yaw_axis else 3
        if len(limits.joints) != n:
            raise InvalidRequestError('number of joint limits', len(limits.joints), str(n))
        self._radial = np.stack([np.cos(AZIMUTHS), np.sin(AZIMUTHS), np.zeros(3)], axis=1)
        self._tangent = np.stack([-np.sin(AZIMUTHS), np.cos(AZIMUTHS), np.zeros(3)], axis=1)
        self._offset = (geometry.base_radius - geometry.platform_radius) * self._radial
        self._tool = np.array([0.0, 0.0, -geometry.tool_offset])
        m = inertia
        elbow = m.elbow_fraction * m.forearm_mass
        arm = geometry.upper_arm
        self._arm_axis_inertia = (m.motor_inertia + elbow * arm ** 2
                                  + m.upper_arm_mass * (arm ** 2 / 12.0 + m.upper_arm_com ** 2))
        self._arm_moment = (m.upper_arm_mass * m.upper_arm_com + elbow * arm) * GRAVITY
        self._platform_mass = (m.platform_mass + m.payload_mass
                               + 3.0 * (1.0 - m.elbow_fraction) * m.forearm_mass)
        self.kernel_parameters = np.concatenate([
            [geometry.upper_arm, geometry.base_radius - geometry.platform_radius,
             geometry.forearm, self._arm_axis_inertia, self._arm_moment, self._platform_mass,
             inertia.tool_inertia, GRAVITY], self._radial[:, 0], self._radial[:, 1]])
        self.model = self._pinocchio_model()
        self.data = self.model.createData()
        self.home = (np.asarray(home, dtype=float) if home is not None
                     else self.inverse_kinematics(np.array([[0.0, 0.0, self.nominal_z]]),
                                                  rotation_z(np.zeros(1)))[0])

    @property
    def nominal_z(self) -> float:
        """Height of the tool point with all arms horizontal lowered by 30 degrees [m]."""
        g = self.geometry
        reach = g.base_radius - g.platform_radius + g.upper_arm * math.cos(math.radians(30.0))
        drop = g.upper_arm * math.sin(math.radians(30.0))
        return -drop - math.sqrt(max(g.forearm ** 2 - reach ** 2, 0.0)) - g.tool_offset

    def _pinocchio_model(self) -> pin.Model:
        g, m = self.geometry, self.inertia
        model = pin.Model()
        model.name = self.name
        elbow = m.elbow_fraction * m.forearm_mass
        rod = m.upper_arm_mass * g.upper_arm ** 2 / 12.0
        for i, azimuth in enumerate(AZIMUTHS):
            placement = pin.SE3(rotation_z(np.array(azimuth)), g.base_radius * self._radial[i])
            joint = model.addJoint(0, pin.JointModelRY(), placement, f'arm_{i + 1}')
            arm = pin.Inertia(m.upper_arm_mass, np.array([m.upper_arm_com, 0.0, 0.0]),
                              np.diag([1e-6, rod + m.motor_inertia, rod]))
            lump = pin.Inertia(elbow, np.array([g.upper_arm, 0.0, 0.0]), np.zeros((3, 3)))
            model.appendBodyToJoint(joint, arm + lump, pin.SE3.Identity())
        joint = model.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), 'platform')
        model.appendBodyToJoint(joint, pin.Inertia(self._platform_mass, np.zeros(3),
                                                   np.eye(3) * 1e-6), pin.SE3.Identity())
        if self.yaw_axis:
            joint = model.addJoint(joint, pin.JointModelRZ(), pin.SE3.Identity(), 'tool')
            model.appendBodyToJoint(joint, pin.Inertia(0.0, np.zeros(3), np.diag(
                [1e-9, 1e-9, m.tool_inertia])), pin.SE3.Identity())
        return model

    # Kinematics -------------------------------------------------------------------------

    def _ik_terms(self, platform: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per arm, the angle of (A, B) and C / rho of A cos(theta) + B sin(theta) = C, (N, 3).

        The arm reaches its platform point iff |C / rho| <= 1 (NaN where rho = 0).
        """
        g = self.geometry
        a = platform @ self._radial.T + g.platform_radius - g.base_radius
        y = platform @ self._tangent.T
        z = platform[:, 2:3]
        big_a = -2.0 * g.upper_arm * a
        big_b = 2.0 * g.upper_arm * z
        big_c = g.forearm ** 2 - g.upper_arm ** 2 - a ** 2 - y ** 2 - z ** 2
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = big_c / np.hypot(big_a, big_b)
        return np.arctan2(big_b, big_a), ratio

    def _arm_angles(self, platform: np.ndarray, t: Optional[np.ndarray]) -> np.ndarray:
        """Elbow-out arm angles (N, 3) for platform centres (N, 3); raises if unreachable."""
        g = self.geometry
        phase, ratio = self._ik_terms(platform)
        bad = ~(np.abs(ratio) <= 1.0)
        if np.any(bad):
            k, i = np.argwhere(bad)[0]
            reason = (f'arm {i + 1} cannot reach: |C/rho| = {abs(ratio[k, i]):.6g} > 1 '
                      f'(distance from its motor axis outside [|l - L|, l + L] = '
                      f'[{abs(g.forearm - g.upper_arm):g}, {g.forearm + g.upper_arm:g}] m)')
            raise UnreachableError(platform[k] + self._tool, reason,
                                   None if t is None else float(t[k]))
        return phase + np.arccos(ratio)

    def reachable(self, position: np.ndarray) -> np.ndarray:
        """Which tool positions (N, 3) are reachable, within the arm limits and not singular."""
        platform = self._platform(np.atleast_2d(np.asarray(position, dtype=float)))
        phase, ratio = self._ik_terms(platform)
        ok = np.all(np.abs(ratio) <= 1.0, axis=1)
        theta = phase + np.arccos(np.clip(ratio, -1.0, 1.0))
        bounds = self.limits.array('position')[:3]
        ok &= np.all((theta >= bounds[:, 0]) & (theta <= bounds[:, 1]), axis=1)
        measure = self._measures(self._forearms(platform, theta), theta)[0]
        return ok & (measure >= self.singularity_threshold)

    def _arms(self, theta: np.ndarray):
        """Elbow points and their derivatives by theta, each (N, 3 arms, 3 xyz)."""
        length = self.geometry.upper_arm
        c, s = length * np.cos(theta), length * np.sin(theta)
        cos_phi, sin_phi = self._radial[:, 0], self._radial[:, 1]
        elbow = np.empty(theta.shape + (3,))
        d1 = np.empty(theta.shape + (3,))
        elbow[..., 0], elbow[..., 1], elbow[..., 2] = c * cos_phi, c * sin_phi, -s
        d1[..., 0], d1[..., 1], d1[..., 2] = -s * cos_phi, -s * sin_phi, -c
        return elbow, d1, -elbow

    def _platform(self, position: np.ndarray) -> np.ndarray:
        return position - self._tool

    def forward_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool position (N, 3) [m] and orientation (N, 3, 3) of joint positions (N, n).

        Raises:
            UnreachableError: The forearms cannot close for these arm angles.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        elbow, _, _ = self._arms(q[:, :3])
        centres = elbow + self._offset[None]  # spheres of radius l the platform centre is on
        c1, c2, c3 = centres[:, 0], centres[:, 1], centres[:, 2]
        d_vec = c2 - c1
        d = np.linalg.norm(d_vec, axis=1)
        ex = d_vec / d[:, None]
        w = c3 - c1
        i = np.sum(ex * w, axis=1)
        ey = w - i[:, None] * ex
        j = np.linalg.norm(ey, axis=1)
        ey = ey / j[:, None]
        ez = np.cross(ex, ey)
        x = d / 2.0
        y = (i ** 2 + j ** 2 - 2.0 * i * x) / (2.0 * j)
        h2 = self.geometry.forearm ** 2 - x ** 2 - y ** 2
        if np.any(h2 < 0.0):
            k = int(np.argmax(h2 < 0.0))
            raise UnreachableError(np.full(3, math.nan), f'forearms cannot close at arm angles '
                                   f'{q[k, :3].tolist()} rad (sphere gap {h2[k]:.3g} m^2)')
        h = np.sqrt(h2)
        sign = np.where(ez[:, 2] > 0.0, -1.0, 1.0)  # the lower of the two intersections
        platform = c1 + x[:, None] * ex + y[:, None] * ey + (sign * h)[:, None] * ez
        yaw = q[:, 3] if self.yaw_axis else np.zeros(len(q))
        return platform + self._tool, rotation_z(yaw)

    def inverse_kinematics(self, position: np.ndarray, rotation: np.ndarray,
                           t: Optional[np.ndarray] = None,
                           seed: Optional[np.ndarray] = None) -> np.ndarray:
        """Joint positions (N, n) for tool poses, closed form (elbow-out branch).

        The yaw of ``rotation`` about z drives the fourth axis (unwrapped along the
        samples, starting nearest the seed or home); tilt is ignored, as the platform
        of a Delta cannot tilt. Raises UnreachableError or SingularityError.
        """
        position = np.atleast_2d(np.asarray(position, dtype=float))
        theta = self._compiled_arm_angles(position)
        if theta is None:  # the NumPy form names the unreachable or singular pose
            theta = self._arm_angles(self._platform(position), t)
            self._check_singularity(self._forearms(self._platform(position), theta), theta, t)
        if not self.yaw_axis:
            return theta
        rotation = np.asarray(rotation, dtype=float).reshape(-1, 3, 3)
        yaw = np.empty(len(rotation))
        sample_kernels.unwrap(sample_kernels.frozen(np.arctan2(rotation[:, 1, 0],
                                                               rotation[:, 0, 0])), yaw)
        reference = self.home[3] if seed is None and hasattr(self, 'home') else (
            0.0 if seed is None else float(seed[3]))
        yaw = yaw + 2.0 * math.pi * round((reference - yaw[0]) / (2.0 * math.pi))
        return np.column_stack([theta, yaw])

    def tool_yaw(self, q: np.ndarray) -> float:
        """Angle of the tool rotation axis [rad], unwrapped (0 without a rotation axis)."""
        return float(np.asarray(q, dtype=float)[3]) if self.yaw_axis else 0.0

    def warm_up(self) -> None:
        """Run the compiled conversion once on a short move at home, with the planner's types."""
        from bspline_pnp.motion.planner import plan  # the planner does not depend on the robots
        home, _ = self.forward_kinematics(self.home[None])
        start = tuple(float(v) for v in home[0])
        move = plan(start, (start[0] + 0.01, start[1], start[2]), 0.01, None, T=0.05,
                    k=(0.3, 0.1))
        self.motion_and_torques(cartesian_trajectory(move.samples))
        self.grid_timing(move, np.linspace(0.0, move.T, 3), self.limits)
        for check in (True, False):
            self.plan_joint_samples(move.samples, check, self.limits, 1e-3)
        self.inverse_kinematics(home, rotation_z(np.zeros(1)))

    def _compiled_arm_angles(self, position: np.ndarray) -> Optional[np.ndarray]:
        """Arm angles (N, 3) by the compiled kernel, or None if a pose is not fine."""
        zeros = np.zeros_like(position)
        out = self._compiled_motion(position, zeros, zeros, zeros)
        return None if out is None else out[0][:, :3]

    def _compiled_motion(self, *motion: np.ndarray) -> Optional[tuple[np.ndarray, ...]]:
        """Arm q, qd, qdd, qddd, torque and holding torque by the compiled kernel.

        Args:
            *motion: Tool position, velocity, acceleration and jerk, (N, 3) each.

        Returns:
            Six (N, n) arrays whose first three columns are the arms' (the kernel writes
            them; a tool axis's column is left to the caller), or None if a sample is
            unreachable or too close to a singularity.
        """
        from bspline_pnp.robots import delta_kernels as kernels  # numba: only where needed
        out = tuple(np.empty((len(motion[0]), 4 if self.yaw_axis else 3)) for _ in range(6))
        bad = kernels.joint_motion(self.kernel_parameters, self.geometry.tool_offset,
                                   self.singularity_threshold,
                                   *(np.ascontiguousarray(a, dtype=float) for a in motion), *out,
                                   True)
        return out if bad < 0 else None

    def _forearms(self, platform: np.ndarray, theta: np.ndarray) -> np.ndarray:
        elbow, _, _ = self._arms(theta)
        return platform[:, None, :] - self._offset[None] - elbow

    def singularity(self, q: np.ndarray) -> np.ndarray:
        """Singularity measure in [0, 1] for joint positions (N, n) (see the module docs)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        position, _ = self.forward_kinematics(q)
        return self._measures(self._forearms(self._platform(position), q[:, :3]), q[:, :3])[0]

    def _measures(self, forearm: np.ndarray, theta: np.ndarray):
        g = self.geometry
        _, d1, _ = self._arms(theta)
        serial = np.min(np.abs(np.sum(forearm * d1, axis=2)), axis=1) / (g.forearm * g.upper_arm)
        parallel = np.abs(np.linalg.det(forearm)) / g.forearm ** 3
        return np.minimum(serial, parallel), serial, parallel

    def _check_singularity(self, forearm: np.ndarray, theta: np.ndarray,
                           t: Optional[np.ndarray]) -> None:
        measure, serial, parallel = self._measures(forearm, theta)
        bad = measure < self.singularity_threshold
        if np.any(bad):
            k = int(np.argmax(bad))
            kind = 'serial (arm and forearm in line)' if serial[k] <= parallel[k] else \
                'parallel (forearms coplanar)'
            raise SingularityError(float(measure[k]), self.singularity_threshold, kind,
                                   None if t is None else float(t[k]))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Forward Jacobian d(x, y, z[, yaw])/dq, shape (N, m, n), m = n."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        position, _ = self.forward_kinematics(q)
        forearm = self._forearms(self._platform(position), q[:, :3])
        _, d1, _ = self._arms(q[:, :3])
        diagonal = np.sum(forearm * d1, axis=2)
        arms = np.linalg.solve(forearm, diagonal[:, :, None] * np.eye(3)[None])
        if not self.yaw_axis:
            return arms
        out = np.zeros((len(q), 4, 4))
        out[:, :3, :3] = arms
        out[:, 3, 3] = 1.0
        return out

    def joint_motion(self, trajectory: CartesianTrajectory) -> JointMotion:
        """Joint motion along a trajectory: closed-form IK, then exact derivatives.

        With the forearm s_i, the elbow derivatives E', E'', E''' and d = s_i . E'_i:
        qd = s . v / d; qdd = (s . a - (s . E'') qd^2 + |s'|^2) / d with s' = v - E' qd;
        qddd = (s . (j - E''' qd^3 - 3 E'' qd qdd) + 3 s' . s'') / d with
        s'' = a - E'' qd^2 - E' qdd.
        """
        t = trajectory.t
        self._check_fixed_yaw(trajectory)
        platform = self._platform(trajectory.position)
        theta = self._arm_angles(platform, t)
        forearm = self._forearms(platform, theta)
        self._check_singularity(forearm, theta, t)
        _, d1, d2 = self._arms(theta)
        d3 = -d1
        v = trajectory.velocity[:, None, :]
        a = trajectory.acceleration[:, None, :]
        jerk = trajectory.jerk[:, None, :]
        diagonal = np.sum(forearm * d1, axis=2)
        qd = np.sum(forearm * v, axis=2) / diagonal
        s1 = v - d1 * qd[..., None]
        qdd = (np.sum(forearm * a, axis=2) - np.sum(forearm * d2, axis=2) * qd ** 2
               + np.sum(s1 * s1, axis=2)) / diagonal
        s2 = a - d2 * (qd ** 2)[..., None] - d1 * qdd[..., None]
        rhs = jerk - d3 * (qd ** 3)[..., None] - 3.0 * d2 * (qd * qdd)[..., None]
        qddd = (np.sum(forearm * rhs, axis=2) + 3.0 * np.sum(s1 * s2, axis=2)) / diagonal
        parts = [theta, qd, qdd, qddd]
        if self.yaw_axis:
            parts = [np.column_stack([p, trajectory.yaw[:, r]]) for r, p in enumerate(parts)]
        check_branch(self.joint_names, t, *parts[:3])
        return JointMotion(t, *parts)

    def _check_fixed_yaw(self, trajectory: CartesianTrajectory) -> None:
        """Refuse a yaw change when this Delta has no rotation axis."""
        yaw = trajectory.yaw[:, 0]
        if not self.yaw_axis and np.any(np.abs(yaw - yaw[0]) > 1e-12):
            raise InvalidRequestError('yaw change', float(yaw[-1] - yaw[0]),
                                      '0 (this Delta has no rotation axis)')

    def motion_and_torques(self, trajectory: CartesianTrajectory
                           ) -> tuple[JointMotion, np.ndarray, np.ndarray]:
        """Joint motion and torques by the compiled form of joint_motion and motion_torques.

        Any sample the kernel finds unreachable or too close to a singularity is handed to
        the NumPy form, which raises the typed error naming it.
        """
        from bspline_pnp.robots import delta_kernels as kernels  # numba: only where needed
        self._check_fixed_yaw(trajectory)
        frozen = sample_kernels.frozen
        *parts, tau, gravity = out = tuple(
            np.empty((len(trajectory.t), 4 if self.yaw_axis else 3)) for _ in range(6))
        bad, flip = kernels.path_motion(
            self.kernel_parameters, self.geometry.tool_offset, self.singularity_threshold,
            frozen(trajectory.position), frozen(trajectory.velocity),
            frozen(trajectory.acceleration), frozen(trajectory.jerk), frozen(trajectory.yaw),
            self.inertia.tool_inertia, BRANCH_CHECK, frozen(trajectory.t), *out)
        if bad >= 0:
            return super().motion_and_torques(trajectory)
        check_branch(self.joint_names, trajectory.t, *parts[:3], flip=flip)
        return JointMotion(trajectory.t, *parts), tau, gravity

    def grid_timing(self, move, t: np.ndarray, limits: JointLimits):
        """Time a polynomial move by the joint limits on the grid t, in one compiled call.

        Returns what ``plan_for_robot`` computes from ``move.evaluate(t)``,
        ``motion_and_torques`` and ``joint_cycle_time`` (a CycleTime), bit for bit; None
        where that general path must run (no tool axis, another profile, or a sample it
        must name in an error). A branch flip is not looked for on the grid (see
        ``delta_kernels.grid_timing``): the plan's own samples are checked for it.
        """
        from bspline_pnp.motion.indices import PolynomialMotion
        from bspline_pnp.motion.planner import sample_axes
        from bspline_pnp.robots import delta_kernels as kernels  # numba: only where needed
        from bspline_pnp.robots import joint_timing
        profile, frame = move.profile, move.frame
        if not self.yaw_axis or not isinstance(profile, PolynomialMotion):
            return None
        table = joint_timing.limit_table(limits)
        peaks = np.empty_like(table)
        axes = sample_axes(frame)
        if kernels.grid_timing(profile.curve.breaks, profile.curve.coeffs, t, move.T, axes,
                               frame.origin, move.yaw_start, move.yaw_change,
                               self.kernel_parameters, self.geometry.tool_offset,
                               self.singularity_threshold, self.inertia.tool_inertia, table,
                               peaks):
            return None
        return joint_timing.cycle_time_of_peaks(peaks, move.T, limits)

    def plan_joint_samples(self, samples, check: bool, limits: JointLimits,
                           check_period: float) -> Optional[JointSamples]:
        """Return the checked JointSamples of a plan's own samples, from one compiled call.

        What ``plan_for_robot`` gets from ``motion_and_torques`` of the samples and
        ``samples_of``, bit for bit; None where that general path must run (no tool axis,
        samples more than ``check_period`` apart, or a sample or limit it must name).
        """
        from bspline_pnp.robots import delta_kernels as kernels  # numba: only where needed
        if not self.yaw_axis:
            return None
        frozen = sample_kernels.frozen
        out = tuple(np.empty((len(samples.t), 4)) for _ in range(6))
        if kernels.plan_joints(
                frozen(samples.t), frozen(samples.position), frozen(samples.velocity),
                frozen(samples.acceleration), frozen(samples.jerk), frozen(samples.yaw),
                frozen(samples.yaw_rate), frozen(samples.yaw_acceleration),
                frozen(samples.yaw_jerk), self.kernel_parameters, self.geometry.tool_offset,
                self.singularity_threshold, self.inertia.tool_inertia, BRANCH_CHECK,
                check_period, *compiled_bounds(limits, check), *out):
            return None
        return JointSamples(self.joint_names, samples.t, *(readonly(a) for a in out[:5]))

    # Dynamics ---------------------------------------------------------------------------

    def _platform_motion(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray):
        """Forearms, D and the platform velocity and acceleration for motor motion (N, n).

        From the constraint derivatives: S pd = D qd and S pdd = D qdd + c with
        c_i = (s_i . E''_i) qd_i^2 - |pd - E'_i qd_i|^2.
        """
        theta = q[:, :3]
        position, _ = self.forward_kinematics(q)
        forearm = self._forearms(self._platform(position), theta)
        _, d1, d2 = self._arms(theta)
        diagonal = np.sum(forearm * d1, axis=2)
        pd = np.linalg.solve(forearm, (diagonal * qd[:, :3])[..., None])[..., 0]
        s1 = pd[:, None, :] - d1 * qd[:, :3, None]
        bias = np.sum(forearm * d2, axis=2) * qd[:, :3] ** 2 - np.sum(s1 * s1, axis=2)
        pdd = np.linalg.solve(forearm, (diagonal * qdd[:, :3] + bias)[..., None])[..., 0]
        return forearm, diagonal, pd, pdd

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Motor torques (N, n) [N m]: tau = J_c^T RNEA(x, xd, xdd) in closed form."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        forearm, diagonal, _, pdd = self._platform_motion(q, qd, qdd)
        force = self._platform_mass * (pdd + np.array([0.0, 0.0, GRAVITY]))
        # J^T f = D S^-T f
        mapped = diagonal * np.linalg.solve(np.transpose(forearm, (0, 2, 1)),
                                            force[..., None])[..., 0]
        arms = self._arm_axis_inertia * qdd[:, :3] - self._arm_moment * np.cos(q[:, :3]) + mapped
        if not self.yaw_axis:
            return arms
        return np.column_stack([arms, self.inertia.tool_inertia * qdd[:, 3]])

    def motion_torques(self, trajectory: CartesianTrajectory,
                       motion: JointMotion) -> tuple[np.ndarray, np.ndarray]:
        """Feed-forward torques and their gravity part (N, n), from the known platform motion.

        The same closed form as :meth:`inverse_dynamics`, without the forward kinematics:
        the trajectory already gives the platform acceleration.
        """
        theta = motion.position[:, :3]
        forearm = self._forearms(self._platform(trajectory.position), theta)
        _, d1, _ = self._arms(theta)
        diagonal = np.sum(forearm * d1, axis=2)
        forces = self._platform_mass * np.stack(
            [trajectory.acceleration + np.array([0.0, 0.0, GRAVITY]),
             np.broadcast_to([0.0, 0.0, GRAVITY], trajectory.acceleration.shape)], axis=2)
        mapped = diagonal[..., None] * np.linalg.solve(np.transpose(forearm, (0, 2, 1)), forces)
        holding = -self._arm_moment * np.cos(theta)
        tau = self._arm_axis_inertia * motion.acceleration[:, :3] + holding + mapped[..., 0]
        gravity = holding + mapped[..., 1]
        if self.yaw_axis:
            tau = np.column_stack([tau, self.inertia.tool_inertia * motion.acceleration[:, 3]])
            gravity = np.column_stack([gravity, np.zeros(len(gravity))])
        return tau, gravity

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Return the holding torques (N, n) [N m]."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        zeros = np.zeros_like(q)
        return self.inverse_dynamics(q, zeros, zeros)

    def tree_state(self, q: np.ndarray, qd: np.ndarray):
        """Return the Pinocchio tree configuration and velocity, and J_c, of one state (n,)."""
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        position, _ = self.forward_kinematics(q[None])
        jac = self.jacobian(q[None])[0]
        n = len(q)
        jc = np.zeros((self.model.nv, n))
        jc[:3, :3] = np.eye(3)
        jc[3:6, :3] = jac[:3, :3]
        if self.yaw_axis:
            jc[6, 3] = 1.0
        platform = self._platform(position)[0]
        x = np.concatenate([q[:3], platform, q[3:]])
        return x, jc @ qd, jc

    def forward_dynamics_pinocchio(self, q: np.ndarray, qd: np.ndarray,
                                   tau: np.ndarray) -> np.ndarray:
        """Motor accelerations (n,) from the reduced Pinocchio dynamics J_c^T M J_c.

        The reference for :meth:`forward_dynamics`: Pinocchio's CRBA and non-linear
        effects of the tree, reduced through the closed-chain Jacobian.
        """
        x, xd, jc = self.tree_state(q, qd)
        mass = pin.crba(self.model, self.data, x)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = pin.nonLinearEffects(self.model, self.data, x, xd)
        q, qd = np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None]
        drift = np.zeros(self.model.nv)  # tree acceleration at zero motor acceleration
        drift[3:6] = self._platform_motion(q, qd, np.zeros_like(q))[3][0]
        bias = bias + mass @ drift
        return np.linalg.solve(jc.T @ mass @ jc, np.asarray(tau, dtype=float) - jc.T @ bias)

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Motor accelerations (n,) of one state under torques tau (n,)."""
        return self.dynamics(q, qd, tau)[0]

    def dynamics(self, q, qd, tau) -> tuple[np.ndarray, np.ndarray]:
        """Motor accelerations (n,) and tool acceleration (3,) [m/s^2] of one state.

        The compiled closed form (``delta_kernels.dynamics``) of the model of
        :meth:`forward_dynamics_pinocchio`.

        Raises:
            UnreachableError: The forearms cannot close at these arm angles.
        """
        from bspline_pnp.robots import delta_kernels as kernels  # numba: only where needed
        qdd = np.empty(len(q))
        acceleration = np.empty(3)
        if not kernels.dynamics(self.kernel_parameters, np.asarray(q, dtype=float),
                                np.asarray(qd, dtype=float), np.asarray(tau, dtype=float),
                                qdd, acceleration):
            raise UnreachableError(np.full(3, math.nan), f'forearms cannot close at arm angles '
                                   f'{list(np.asarray(q)[:3])} rad')
        return qdd, acceleration

    def tip_acceleration(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Tool-point acceleration (3,) [m/s^2] of one state, from the loop constraints."""
        as_row = (np.asarray(x, dtype=float)[None] for x in (q, qd, qdd))
        return self._platform_motion(*as_row)[3][0]

    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Kinetic plus potential energy [J] from Pinocchio."""
        x, xd, _ = self.tree_state(q, qd)
        kinetic = pin.computeKineticEnergy(self.model, self.data, x, xd)
        return float(kinetic + pin.computePotentialEnergy(self.model, self.data, x))
