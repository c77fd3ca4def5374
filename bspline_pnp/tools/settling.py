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

"""Arriving settled: shaped and unshaped plans against the peers, each torque-feasible.

Every method's move is run through the closed-loop simulator of the default robot, whose
plant modes are the robot file's (nominal) unless given. Fair terms:

* **Torque-feasible T.** Each method gets its own shortest T under the Cartesian limits
  ([v] = 10 m/s, [a] = 160 m/s^2), stretched by uniform time scaling where the robot's
  joint limits need more (with the planner's 10 % torque headroom, so that the drive's
  feedback stays inside the limit). A run whose torque was clipped all the same is marked
  invalid and is not ranked.
* **Time to settle**: from the start of the move until the end-effector acceleration stays
  below 0.5 m/s^2 (when the gripper can release); the residual vibration is the largest
  |end-effector acceleration| after the move.
* **Peers shaped alike**: the peers' torque-feasible moves convolved with the same shapers
  (per axis, in time), re-stretched until they keep the joint limits.
"""

from __future__ import annotations

from dataclasses import replace
import math
from typing import Optional, Sequence

from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.shaping import shapers_for
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.joint_timing import joint_cycle_time
from bspline_pnp.robots.model import cartesian_trajectory, Robot
from bspline_pnp.robots.plan import plan_for_robot, TORQUE_HEADROOM
from bspline_pnp.simulation.closed_loop import Compliance, Reference, Simulator, summarize
from bspline_pnp.simulation.settings import SimulatorConfig
from bspline_pnp.tools import peers
import numpy as np

#: The peers compared, each at its own torque-feasible T.
PEERS = ('piecewise', 'lame', 'toppra', 'ruckig')
SHAPINGS = ('zv', 'zvd', 'ei')
#: Sample period of the simulated moves [s].
PERIOD = 1e-3
OPTIONS = {'out_of_domain': 'optimize'}


def benchmark_moves() -> list:
    """(name, start, goal, height): the EAC and the 15 moves of the peers benchmark."""
    out = [('EAC', (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8), 0.025)]
    grid = [(w, h, 0.0, -0.85) for w in (0.1, 0.3, 0.5) for h in (0.02, 0.05, 0.2)]
    grid += [(1.0, h, 0.0, -0.7) for h in (0.02, 0.05, 0.1)]
    grid += [(0.3, 0.05, 0.05, -0.85), (0.5, 0.05, -0.1, -0.8), (0.7, 0.1, 0.1, -0.85)]
    for width, height, dz, z in grid:
        name = f'w{width:g} h{height:g}' + (f' dz{dz:+g}' if dz else '')
        out.append((name, (-width / 2, 0.0, z), (width / 2, 0.0, z + dz), height))
    return out


def scaled(move: peers.Move, T: float) -> peers.Move:  # noqa: N803
    """Re-time the same path uniformly to last T [s] (samples at PERIOD)."""
    k = T / move.T
    t = np.arange(int(math.floor(T / PERIOD + 1e-9)) + 1) * PERIOD
    t[-1] = T
    old = np.minimum(t / k, move.T)
    columns = [_interp(old, move.t, getattr(move, name)) / k ** r
               for r, name in enumerate(('position', 'velocity', 'acceleration', 'jerk'))]
    return replace(move, T=float(T), t=t, position=columns[0], velocity=columns[1],
                   acceleration=columns[2], jerk=columns[3])


def _interp(x: np.ndarray, xp: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(x, xp, values[:, j]) for j in range(values.shape[1])])


def joint_T(robot: Robot, move: peers.Move,  # noqa: N802
            headroom: float = TORQUE_HEADROOM) -> float:
    """Shortest T [s] at which the uniformly re-timed move keeps every joint limit."""
    limits = robot.limits.with_torque_headroom(headroom)
    trajectory = cartesian_trajectory(move.samples())
    motion, torque, gravity = robot.motion_and_torques(trajectory)
    return joint_cycle_time(motion, torque - gravity, gravity, move.T, limits).T


def torque_feasible(robot: Robot, move: peers.Move) -> peers.Move:
    """Return the move at the larger of its own T and its joint-limit T."""
    needed = joint_T(robot, move)
    return scaled(move, needed) if needed > move.T else move


def shape_move(move: peers.Move, shapers: tuple) -> peers.Move:
    """Convolve a sampled move with (horizontal, vertical) shapers in time.

    Along u (the move's horizontal direction) and v (z) each axis is the weighted sum of
    the move delayed by the impulse times; every derivative alike (linear interpolation
    between the samples at PERIOD, exact at the impulse times that fall on the grid).
    """
    delay = max(s.delay for s in shapers)
    T = move.T + delay  # noqa: N806
    t = np.arange(int(math.floor(T / PERIOD + 1e-9)) + 1) * PERIOD
    t[-1] = T
    u, z = move.u_axis, np.array([0.0, 0.0, 1.0])
    out = []
    for r, name in enumerate(('position', 'velocity', 'acceleration', 'jerk')):
        values = getattr(move, name)
        parts = {}
        for axis, (direction, shaper_) in enumerate(((u, shapers[0]), (z, shapers[1]))):
            column = values @ direction
            total = np.zeros_like(t)
            for amplitude, time in zip(shaper_.amplitudes, shaper_.times):
                total += amplitude * np.interp(t - time, move.t, column,
                                               left=column[0], right=column[-1])
            parts[axis] = total
        rest = values - np.outer(values @ u, u) - np.outer(values @ z, z)  # lateral: none
        lateral = _interp(np.minimum(t, move.T), move.t, rest)
        out.append(np.outer(parts[0], u) + np.outer(parts[1], z) + lateral)
    return replace(move, method=f'{move.method}+shaped', T=float(T), t=t, position=out[0],
                   velocity=out[1], acceleration=out[2], jerk=out[3])


def shaped_feasible(robot: Robot, move: peers.Move, shapers: tuple,
                    steps: int = 6) -> peers.Move:
    """Shape a torque-feasible move, stretched until the shaped one keeps the joint limits."""
    base = move
    shaped = shape_move(base, shapers)
    for _ in range(steps):
        needed = joint_T(robot, shaped)
        if needed <= shaped.T * (1.0 + 1e-9):
            return shaped
        base = scaled(base, base.T + (needed - shaped.T) * 1.001)
        shaped = shape_move(base, shapers)
    return shaped


def simulate(config: SimulatorConfig, move: peers.Move,
             compliances: Sequence[Compliance] = ()) -> dict:
    """Closed-loop run of a move: T, torque, clipping, residuals, time to settle.

    ``compliances`` are other plant modes to evaluate the same run against (the modes are
    one-way coupled: the tool-point acceleration of the run drives each of them). The run
    is a study's (``execute(limits=False)``): a peer's move that keeps the joint limits at
    its samples but not quite between them (the node's simulator refuses it) runs all the
    same; the torque is clipped at its limits and the clipped steps counted as always.
    """
    robot = config.robot
    joints = robot.joint_samples(cartesian_trajectory(move.samples()), False)
    reference = Reference.from_samples(joints)
    simulator = Simulator(robot, config.simulation, reference.position[0])
    record = simulator.execute(reference, limits=False)
    summary = summarize(record, robot.joint_names, config.simulation)
    out = {'T': move.T, 'torque': max(summary['peak_torque'].values()),
           'clipped': summary['saturated_steps'], 'residual_u': summary['residual_u'],
           'residual_v': summary['residual_v'], 'settle_time': summary['settle_time'],
           'valid': summary['saturated_steps'] == 0}
    if compliances:
        after = record.t > record.duration + 1e-12
        out['plants'] = []
        for compliance in compliances:
            peak = np.max(np.abs(record.respond(compliance)[after]), axis=0)
            out['plants'].append((float(peak[0]), float(peak[1])))
    return out


def own_moves(robot: Robot, start, goal, height: float, shaping: str = 'none'
              ) -> dict:
    """Every method's torque-feasible move of one pick-and-place (shaped alike if asked)."""
    out = {}
    result = plan_for_robot(robot, start, goal, height, PAPER_LIMITS, period=PERIOD,
                            **OPTIONS)
    out['bspline'] = peers.from_plan(result.cartesian, 'bspline')
    for kind in SHAPINGS:
        shaped = plan_for_robot(robot, start, goal, height, PAPER_LIMITS, period=PERIOD,
                                shaping=kind, **OPTIONS)
        out[f'bspline+{kind}'] = peers.from_plan(shaped.cartesian, f'bspline+{kind}')
    for method in PEERS:
        if method == 'lame' and start[2] != goal[2]:
            continue  # the Lame baseline needs a symmetric path
        move = torque_feasible(robot, peers.move_of(method, start, goal, height, PAPER_LIMITS,
                                                    PERIOD, **OPTIONS))
        out[method] = move
        if shaping != 'none':
            shapers = shapers_for(shaping, robot.modes)
            out[f'{method}+{shaping}'] = shaped_feasible(robot, move, shapers)
    return out


def off_plants(robot: Robot, errors: Sequence[float]) -> list:
    """Plants whose two modes are the robot file's frequencies times (1 + error)."""
    modes = {m.axis: m for m in robot.modes}
    return [Compliance(modes['horizontal'].frequency * (1 + e),
                       modes['vertical'].frequency * (1 + e), modes['horizontal'].damping,
                       modes['vertical'].damping) for e in errors]


def frequency_errors(config: SimulatorConfig, errors: Sequence[float],
                     move: Optional[tuple] = None) -> dict:
    """Residual vibration on plants whose modes are off by each relative error, per shaper.

    The plan is made with the robot file's modes; the plant's frequencies are the file's
    times (1 + error) on both axes, damping unchanged.
    """
    robot = config.robot
    name, start, goal, height = move or benchmark_moves()[0]
    plants = off_plants(robot, errors)
    out = {'move': name, 'errors': list(errors), 'methods': {}}
    for kind in ('none', *SHAPINGS):
        result = plan_for_robot(robot, start, goal, height, PAPER_LIMITS, period=PERIOD,
                                shaping=kind, **OPTIONS)
        run = simulate(config, peers.from_plan(result.cartesian), plants)
        out['methods'][kind] = {'T': result.T, 'plants': run['plants'],
                                'valid': run['valid']}
    return out


def study(config: SimulatorConfig, shaping: str = 'zvd',
          moves: Optional[list] = None) -> list:
    """Run every move: each method at its own torque-feasible T, on the nominal plant."""
    rows = []
    for name, start, goal, height in moves or benchmark_moves():
        row = {'move': name, 'lambda': plan(start, goal, height, PAPER_LIMITS,
                                            **OPTIONS).lam, 'methods': {}}
        for method, move in own_moves(config.robot, start, goal, height, shaping).items():
            row['methods'][method] = simulate(config, move)
        rows.append(row)
    return rows
