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

"""The figures that README.md and docs/ quote in their prose, computed from the code.

A page quotes one as ``<!-- value: group.key -->text<!-- /value -->`` (the comments do not
show when the Markdown is rendered); ``bspline-pnp docs`` writes the text, ``--check``
names every one that differs. Each group is computed once per run, only when a page
quotes it:

- ``planner.NAME``, ``simulator.NAME``: a parameter's default with its unit.
- ``delta``, ``scara``: the robots' home pose and the reference move (the paper's EAC) as
  the ``plan`` command plans it, with each timing policy.
- ``eac``: the Cartesian EAC (the paper's k and the table's, the u overshoot).
- ``lut``: the default look-up table's domain, its nodes and its file's own check.
- ``examples``: lambda and T of the moves that docs/method.md shows.
- ``simulate``: the simulated EAC on the default Delta (``bspline-pnp simulate``).
- ``const``: constants of the code (``CONSTANTS``: the simulator's catch-up, the
  planner's and recorder's deadlines).
- ``workspace``: where the everyday moves of ``bspline_pnp.tools.everyday`` are drawn.

Only figures that do not depend on the machine are quoted this way; timings are measured
by ``make bench`` and shown in docs/benchmarks.md, where a test checks they are current.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np

EAC = ('--start', '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8', '--height', '0.025')


def _run(command: str, *argv: str) -> dict:
    """Return what ``bspline-pnp COMMAND ARGV --json`` reports (or the error it raises)."""
    from bspline_pnp.tools.cli import build_parser
    args = build_parser().parse_args([command, *argv])
    with contextlib.redirect_stdout(io.StringIO()):
        return args.function(args)


def _plan(*argv: str) -> dict:
    return _run('plan', *argv)


def _refusal(*argv: str):
    from bspline_pnp.common.errors import RobotError
    try:
        _plan(*argv)
    except RobotError as error:
        return error
    raise AssertionError(f'plan {" ".join(argv)} was not refused')


def _seconds(value: float) -> str:
    return f'{value:.4f} s'


def _peaks(report: dict, joint: str) -> str:
    peaks = report['joints'][joint]
    return (f'{peaks["velocity"]:.1f} rad/s, {peaks["acceleration"]:.0f} rad/s^2, '
            f'{peaks["torque"]:.2f} N m')


def _parameters(node: str) -> dict:
    if node == 'planner':
        from bspline_pnp.ros.planner_settings import PARAMETERS, load_values
    else:
        from bspline_pnp.simulation.settings import PARAMETERS, load_values
    values = load_values()
    out = {}
    for spec in PARAMETERS:
        value = values[spec.name]
        if isinstance(value, (list, tuple)):
            text = '[' + ', '.join(f'{v:g}' for v in value) + ']'
        else:
            text = f'{value:g}' if isinstance(value, float) else str(value)
        out[spec.name] = f'{text} {spec.unit}' if spec.unit else text
    return out


def _delta() -> dict:
    from bspline_pnp.motion.timing import PAPER_LIMITS
    from bspline_pnp.robots.config import load_robot
    from bspline_pnp.robots.plan import plan_for_robot
    from bspline_pnp.robots.thinning import thin
    robot = load_robot('delta')
    position = np.ravel(robot.forward_kinematics(robot.home)[0])[:3]
    both = _plan('--robot', 'delta', *EAC)
    full = _plan('--robot', 'delta', *EAC, '--torque-headroom', '0')
    zvd = _plan('--robot', 'delta', *EAC, '--shaping', 'zvd')
    refused = _refusal('--robot', 'delta', *EAC, '--policy', 'paper', '--torque-headroom', '0')
    joint = both['binding_limit'].split('.')[0]
    move = robot.reference_move
    joints = plan_for_robot(robot, move['start'], move['goal'], move['height'],
                            PAPER_LIMITS).joints
    sent = [thin(joints.t, joints.position, joints.velocity, joints.acceleration, tolerance).size
            for tolerance in (1e-6, 1e-5, 1e-4)]
    return {
        'home_arms': f'{robot.home[0]:.3f} rad ({np.degrees(robot.home[0]):.0f} deg)',
        'home_tool': '(' + ', '.join(f'{v:.3f}'.replace('-0.000', '0') for v in position) + ') m',
        'eac_T': _seconds(both['T']), 'eac_binding': both['binding_limit'],
        'eac_samples': str(both['samples']), 'eac_peaks': _peaks(both, joint),
        'eac_T_full': _seconds(full['T']), 'eac_peaks_full': _peaks(full, joint),
        'thinned': '{} points at 1e-6 rad, {} at 1e-5, {} at 1e-4'.format(*sent),
        'paper_torque': f'{abs(refused.value):.2f} N m', 'paper_joint': refused.joint,
        'paper_at': f'{refused.t:.3f} s', 'paper_limit': f'{float(refused.limit):g} N m',
        'paper_count': str(refused.count),
        'zvd_deviation': f'{1e3 * zvd["path_deviation"]:.1f} mm', 'zvd_T': _seconds(zvd['T'])}


def _scara() -> dict:
    from bspline_pnp.robots.config import load_robot
    move = load_robot('scara').reference_move
    ends = ['--start', *map(str, move['start']), '--goal', *map(str, move['goal']),
            '--height', str(move['height']), '--vmax', '3', '--amax', '30']
    paper = _plan(*ends)  # Eq. 26 alone: the Cartesian plan
    both = _plan('--robot', 'scara', *ends)
    return {'limits': '[v] = 3 m/s, [a] = 30 m/s^2', 'paper_T': _seconds(paper['T']),
            'joint_T': _seconds(both['T']), 'joint_binding': both['binding_limit']}


def _eac() -> dict:
    from bspline_pnp.motion.planner import plan
    from bspline_pnp.motion.timing import PAPER_LIMITS
    table = _plan(*EAC)
    fine = plan((-0.35, 0.0, 0.0), (0.35, 0.0, 0.0), 0.025, PAPER_LIMITS, period=1e-5)
    u, z = fine.samples.position[:, 0] + 0.35, fine.samples.position[:, 2]
    back = int(np.argmin(u))
    return {'table_k': f'k = ({table["k1"]:.3f}, {table["k2"]:.3f})',
            'table_T': _seconds(table['T']),
            'overshoot': f'{-1e3 * u[back]:.2f} mm', 'back_height': f'{1e3 * z[back]:.1f} mm'}


def _lut() -> dict:
    from bspline_pnp.motion.lookup import default_table, paper_table
    from bspline_pnp.motion.optimizer import optimize
    table, paper = default_table(), paper_table()
    check = table.data['check']
    start = table(0.0)
    near = optimize(0.01)
    # where k2 of the paper's cubic (Eq. 23) turns negative, beyond the paper's domain
    roots = np.roots(paper.g2[::-1])
    negative = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > paper.lambda_max)
    return {'nodes': str(len(table.k1)), 'lambda_max': f'{table.lambda_max:g}',
            'k_at_0': f'k1* = {start[0]:.4f}, k2* = {start[1]:.4f}',
            'check_points': str(check['points']), 'per_interval': str(check['per_interval']),
            'loss_max': f'{check["loss_max"]:.2g}',
            'loss_max_at': f'{check["loss_max_at_lambda"]:.2f}',
            'loss_median': f'{check["loss_median"]:.1e}',
            'optimum_0_01': f'k1* = {near.k1:.4f}, k2* = {near.k2:.4f}',
            'paper_k2_negative': f'{negative:.0f}'}


#: The moves docs/method.md shows: a name, then the ``plan`` arguments.
EXAMPLES = {'short': ('--start', '0', '0', '0', '--goal', '0.1', '0', '0', '--height', '0.025'),
            'vertical': ('--start', '0', '0', '0', '--goal', '0', '0', '0.05',
                         '--height', '0.025'),
            'long': ('--start', '0', '0', '0', '--goal', '1.5', '0', '0', '--height', '0.025'),
            'delta_short': ('--robot', 'delta', '--start', '-0.05', '0', '-0.8',
                            '--goal', '0.05', '0', '-0.8', '--height', '0.025')}


def _examples() -> dict:
    from bspline_pnp.motion.planner import plan
    from bspline_pnp.motion.timing import PAPER_LIMITS
    out = {}
    for name, argv in EXAMPLES.items():
        report = _plan(*argv)
        out[f'{name}_lambda'] = f'{report["lambda"]:.3g}'
        out[f'{name}_T'] = _seconds(report['T'])
        out[f'{name}_binding'] = report['binding_limit']
    # method.md's uneven move: 0.4 m, dz = 20 mm, h = 30 mm, so v3 = 50 mm
    fine = plan((0.0, 0.0, 0.0), (0.4, 0.0, 0.02), 0.03, PAPER_LIMITS, period=1e-5)
    out['uneven_above'] = f'{1e3 * (fine.samples.position[:, 2].max() - 0.05):.2f} mm'
    return out


def _workspace() -> dict:
    from bspline_pnp.tools.everyday import WORKSPACES
    delta, scara = WORKSPACES['delta'], WORKSPACES['scara']
    return {'delta_diameter': f'{delta["diameter"]:g} m',
            'delta_z': f'{sum(delta["z"]) / 2:g} m',
            'scara_diameter': f'{scara["diameter"]:g} m'}


def _simulate() -> dict:
    return {'saturated_full': str(_run('simulate', '--torque-headroom', '0')['saturated_steps']),
            'saturated_default': str(_run('simulate')['saturated_steps'])}


#: Code constants the docs quote: key -> (module, name, scale, unit).
CONSTANTS = {
    'catch_up': ('bspline_pnp.ros.simulator_node', 'CATCH_UP', 1.0, 's'),
    'hold': ('bspline_pnp.ros.simulator_node', 'HOLD', 1.0, 's'),
    'late_start': ('bspline_pnp.ros.simulator_node', 'LATE_START', 1000.0, 'ms'),
    'delivery_lead': ('bspline_pnp.ros.planner_node', 'DELIVERY_LEAD', 1000.0, 'ms'),
    'delivery': ('bspline_pnp.simulation.closed_loop', 'DELIVERY', 1e3, 'ms'),
    'hard_stop': ('bspline_pnp.simulation.closed_loop', 'HARD_STOP_MARGIN', 1e2, '%'),
    'answer_deadline': ('bspline_pnp.ros.answers', 'ANSWER_DEADLINE', 1.0, 's'),
    'bringup_stop': ('bspline_pnp.ros.bringup', 'STOP_TIMEOUT', 1.0, 's'),
    'stop_deadline': ('bspline_pnp.ros.node_parameters', 'STOP_DEADLINE', 1.0, 's'),
    'last_plan_ack': ('bspline_pnp.ros.planner_node', 'LAST_PLAN_ACK', 1.0, 's'),
    'stamp_age': ('bspline_pnp.ros.planner_node', 'STAMP_AGE', 1.0, 's'),
    'settling': ('bspline_pnp.ros.planner_node', 'SETTLING', 1.0, 's'),
    'drain': ('bspline_pnp.ros.recorder_node', 'DRAIN_DEADLINE', 1.0, 's'),
    'chunk_period': ('bspline_pnp.ros.bag', 'CHUNK_PERIOD', 1.0, 's'),
    'max_samples': ('bspline_pnp.motion.planner', 'MAX_SAMPLES', 1.0, ''),
}


def _constants() -> dict:
    import importlib
    out = {}
    for key, (module, name, scale, unit) in CONSTANTS.items():
        value = getattr(importlib.import_module(module), name) * scale
        out[key] = f'{value:,g} {unit}'.strip()
    return out


GROUPS = {'planner': lambda: _parameters('planner'),
          'simulator': lambda: _parameters('simulator'),
          'delta': _delta, 'scara': _scara, 'eac': _eac, 'lut': _lut, 'examples': _examples,
          'workspace': _workspace, 'simulate': _simulate, 'const': _constants}


class Values:
    """The quoted figures by 'group.key', each group computed when first asked for."""

    def __init__(self):
        """Start with no group computed."""
        self._groups = {}

    def group(self, name: str) -> dict:
        """Return a group's figures (KeyError: no such group)."""
        if name not in self._groups:
            self._groups[name] = GROUPS[name]()
        return self._groups[name]

    def get(self, key: str):
        """Return the figure's text, or None when there is no such figure."""
        group, _, name = key.partition('.')
        if group not in GROUPS:
            return None
        return self.group(group).get(name)
