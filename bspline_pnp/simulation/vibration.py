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

"""Batch simulation of planned moves, and the paper's residual-vibration comparison.

``simulate_move`` plans one move for a robot (any of the three trajectories) and runs it
through the closed-loop simulator; ``compare_trajectories`` does so for the paper's
EAC at T = 0.25 s with all three trajectories (its Table 3), and sweeps the
end-effector mode's frequency over a range, reusing each run's tool-point acceleration
(the mode is one-way coupled, so the sweep needs no new simulation).
"""

from __future__ import annotations

from typing import Optional, Sequence

from bspline_pnp.motion.timing import CartesianLimits, PAPER_LIMITS
from bspline_pnp.robots.plan import plan_for_robot, TORQUE_HEADROOM
from bspline_pnp.simulation.closed_loop import Compliance, Reference, Simulator, summarize
from bspline_pnp.simulation.settings import SimulatorConfig
import numpy as np

G = 9.8  # the paper's unit of Table 3 [m/s^2]
#: The paper's Table 3: maximal residual vibration [g] along u and v.
PAPER_TABLE_3 = {'lame': (4.20, 3.12), 'piecewise': (3.08, 2.57), 'bspline': (1.63, 1.42)}
METHODS = ('lame', 'piecewise', 'bspline')


def simulate_move(config: SimulatorConfig, method: str = 'bspline', T: Optional[float] = None,
                  start: Optional[Sequence[float]] = None,
                  goal: Optional[Sequence[float]] = None, height: Optional[float] = None,
                  limits: CartesianLimits = PAPER_LIMITS,
                  torque_headroom: float = TORQUE_HEADROOM, shaping: str = 'none'):
    """Plan a move (the robot's reference move by default) and simulate it.

    With T given, the move takes exactly T and joint limits are not enforced on the plan
    (the simulator clips torques at their limits and counts the clipped steps); without
    it, T is the larger of Eq. 26 and the joint-limit T with ``torque_headroom`` (the
    planner node's default).

    Returns:
        (plan, record, summary dict).
    """
    robot = config.robot
    move = robot.reference_move
    start = move['start'] if start is None else start
    goal = move['goal'] if goal is None else goal
    height = move['height'] if height is None else height
    if T is None:
        plan = plan_for_robot(robot, start, goal, height, limits, method=method,
                              torque_headroom=torque_headroom, shaping=shaping)
    else:
        plan = plan_for_robot(robot, start, goal, height, limits, policy='paper', T=T,
                              method=method, enforce_limits=False, shaping=shaping)
    reference = Reference.from_samples(plan.joints)
    simulator = Simulator(robot, config.simulation, reference.position[0])
    record = simulator.execute(reference, limits=T is None)
    summary = summarize(record, robot.joint_names, config.simulation)
    summary.update({'method': method, 'robot': robot.name, 'shaping': shaping,
                    'shaper_delay': plan.cartesian.shaper_delay,
                    'frequency_u': config.simulation.compliance.frequency_u,
                    'frequency_v': config.simulation.compliance.frequency_v})
    return plan, record, summary


def residual_sweep(record, compliance: Compliance, frequencies: np.ndarray) -> np.ndarray:
    """Residual vibration (F, 2) along u and v for modes at each frequency [Hz]."""
    after = record.t > record.duration + 1e-12
    out = np.empty((len(frequencies), 2))
    for i, frequency in enumerate(frequencies):
        mode = Compliance(frequency, frequency, compliance.damping_u, compliance.damping_v)
        out[i] = np.max(np.abs(record.respond(mode)[after]), axis=0)
    return out


def compare_trajectories(config: SimulatorConfig, T: float = 0.25,
                         frequencies: Sequence[float] = tuple(range(10, 61, 2))) -> dict:
    """Run the paper's Table 3 comparison on the robot's EAC, and the frequency sweep.

    Two runs per method: at the paper's T (0.25 s), where a method whose torque the
    simulator clips is marked invalid (``valid`` False) rather than ranked; and at one
    equal T at which every method keeps the torque limits (``equal``): the longest of
    their own joint-limit T with the planner's torque headroom, so that the drive's
    feedback also stays inside the limit.
    """
    frequencies = np.asarray(frequencies, dtype=float)
    out = {'T': T, 'robot': config.robot.name, 'frequencies': frequencies.tolist(),
           'compliance': vars(config.simulation.compliance), 'methods': {}}
    move = config.robot.reference_move
    own = {m: plan_for_robot(config.robot, move['start'], move['goal'], move['height'],
                             PAPER_LIMITS, method=m).T for m in METHODS}
    equal_T = max(own.values())
    out['equal'] = {'T': equal_T, 'own_T': own, 'methods': {}}
    for method in METHODS:
        _, record, summary = simulate_move(config, method, equal_T)
        sweep = residual_sweep(record, config.simulation.compliance, frequencies)
        out['equal']['methods'][method] = {**summary, 'valid': summary['saturated_steps'] == 0,
                                           'sweep_u': sweep[:, 0].tolist(),
                                           'sweep_v': sweep[:, 1].tolist()}
    for method in METHODS:
        _, record, summary = simulate_move(config, method, T)
        sweep = residual_sweep(record, config.simulation.compliance, frequencies)
        out['methods'][method] = {**summary, 'valid': summary['saturated_steps'] == 0,
                                  'sweep_u': sweep[:, 0].tolist(),
                                  'sweep_v': sweep[:, 1].tolist(),
                                  't': record.t.tolist(),
                                  'end_effector': record.end_effector.tolist(),
                                  'torque': record.torque.tolist()}
    return out


def table_text(result: dict) -> str:
    """Write the comparison as text beside the paper's Table 3 (ours in m/s^2 and in g)."""
    methods = result['methods']
    lines = [f'Residual vibration, EAC on {result["robot"]}, T = {result["T"]} s, mode '
             f'{result["compliance"]["frequency_u"]:g} Hz (u) / '
             f'{result["compliance"]["frequency_v"]:g} Hz (v)',
             f'{"":>22}' + ''.join(f'{m:>12}' for m in METHODS) + f'{"B/Lame":>9}'
             f'{"B/Piece":>9}']

    def row(label, values, valid=(True,) * 3, ratios=True):
        text = f'{label:>22}' + ''.join(f'{v:11.2f}' + (' ' if ok else '*')
                                        for v, ok in zip(values, valid))
        if not ratios:
            return text
        for other in (0, 1):  # B-spline against Lame and Piecewise; invalid runs: n/a
            ok = valid[2] and valid[other]
            text += f'{values[2] / values[other]:9.0%}' if ok else f'{"n/a":>9}'
        return text

    def block(runs):
        valid = [runs[m].get('valid', True) for m in METHODS]
        for axis, key in ((0, 'residual_u'), (1, 'residual_v')):
            ours = [runs[m][key] for m in METHODS]
            name = 'uv'[axis]
            lines.append(row(f'ours {name} [m/s^2]', ours, valid))
            lines.append(row(f'ours {name} [g]', [v / G for v in ours], valid, ratios=False))
            if runs is methods:
                lines.append(row(f'paper {name} [g]', [PAPER_TABLE_3[m][axis]
                                                       for m in METHODS]))
        peaks = [max(runs[m]['peak_torque'].values()) for m in METHODS]
        lines.append(f'{"peak torque [N m]":>22}' + ''.join(f'{v:12.1f}' for v in peaks))
        clipped = [runs[m]['saturated_steps'] for m in METHODS]
        lines.append(f'{"clipped steps":>22}' + ''.join(f'{v:12d}' for v in clipped))
        settle = [runs[m]['settle_time'] for m in METHODS]
        lines.append(f'{"time to settle [s]":>22}' + ''.join(
            f'{v:12.3f}' if v is not None else f'{"-":>12}' for v in settle))

    block(methods)
    equal = result.get('equal')
    if equal:
        own = ', '.join(f'{m} {equal["own_T"][m]:.4f}' for m in METHODS)
        lines.append(f'At equal T = {equal["T"]:.4f} s, where every method keeps the torque '
                     f'limits (own joint-limit T: {own} s):')
        block(equal['methods'])
    lines.append('* = the simulator clipped the torque of that run: invalid, not ranked')
    return '\n'.join(lines)


def plot(result: dict, folder: str) -> list:
    """Write the sweep and the end-effector acceleration figures as PNG; return the paths."""
    import os

    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    os.makedirs(folder, exist_ok=True)
    labels = {'lame': 'Lamé curve', 'piecewise': 'Piecewise poly', 'bspline': 'B-spline'}
    paths = []
    figure, axes = pyplot.subplots(1, 2, figsize=(10, 4), sharey=True)
    for axis, name in enumerate(('sweep_u', 'sweep_v')):
        for method in METHODS:
            axes[axis].plot(result['frequencies'], np.array(result['methods'][method][name]) / G,
                            label=labels[method])
        axes[axis].set_xlabel('modal frequency [Hz]')
        axes[axis].set_title(f'residual vibration along {"uv"[axis]}')
        axes[axis].grid(True, alpha=0.3)
    axes[0].set_ylabel('largest |end-effector acceleration| after the move [g]')
    axes[0].legend()
    figure.suptitle(f'EAC on {result["robot"]}, T = {result["T"]} s')
    figure.tight_layout()
    paths.append(os.path.join(folder, 'residual_vibration_sweep.png'))
    figure.savefig(paths[-1], dpi=110)
    pyplot.close(figure)
    figure, axes = pyplot.subplots(2, 1, figsize=(8, 6), sharex=True)
    for method in METHODS:
        data = result['methods'][method]
        acceleration = np.array(data['end_effector']) / G
        for axis in range(2):
            axes[axis].plot(data['t'], acceleration[:, axis], label=labels[method], lw=0.8)
    for axis in range(2):
        axes[axis].axvline(result['T'], color='k', lw=0.5)
        axes[axis].set_ylabel(f'{"uv"[axis]} acceleration [g]')
        axes[axis].grid(True, alpha=0.3)
    axes[1].set_xlabel('time [s]')
    axes[0].legend()
    figure.suptitle('End-effector acceleration (Fig. 13 of the paper, simulated)')
    figure.tight_layout()
    paths.append(os.path.join(folder, 'end_effector_acceleration.png'))
    figure.savefig(paths[-1], dpi=110)
    pyplot.close(figure)
    return paths
