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


"""Side by side with the peers on the same moves and limits; regenerates docs/comparison.md.

Methods (see ``bspline_pnp.tools.peers`` for exactly how each peer is set up): our B-spline with
the paper's T (Eq. 26) and with the joint-limit T of the default Delta, the paper's
Piecewise-poly and Lame-curve baselines, TOPP-RA (time-optimal on our path) and Ruckig
(chained through our via states). Every move is run twice: each method with its own
shortest T, and all methods at one equal T (the longest own T of the move, so that every
method keeps the limits). Figures of merit from samples at 0.1 ms; peak joint torque and
residual vibration from the closed-loop simulator on the default Delta
(the robot file's modes: 20 Hz / 30 Hz, zeta 0.03, 2 s window; a run whose torque was
clipped is marked and not ranked);
planning time of each method at 1 kHz sampling, median and p99.

Writes docs/peers.md (all tables), docs/figures/peers_*.png and the docs/comparison.md section
between the peers markers. Usage: ``make peers`` (or ``python bench/bench_peers.py
[--quick]``; --quick runs three moves with few repeats, to try it out).
"""

import os
import sys

from benchtools import arguments, replace_between, stamp, timed
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.model import cartesian_trajectory
from bspline_pnp.robots.plan import plan_for_robot
from bspline_pnp.simulation.closed_loop import Reference, Simulator, summarize
from bspline_pnp.simulation.settings import build_config, load_values
from bspline_pnp.tools import peers
from bspline_pnp.tools.settling import benchmark_moves
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN, END = '<!-- peers:begin -->', '<!-- peers:end -->'
SETTLING_BEGIN, SETTLING_END = '<!-- settling:begin -->', '<!-- settling:end -->'
OPTIONS = {'out_of_domain': 'optimize'}
DENSE, RATE = 1e-4, 1e-3
OWN = ('bspline', 'bspline_joint', 'piecewise', 'lame', 'toppra', 'ruckig')
EQUAL = ('bspline', 'piecewise', 'lame', 'toppra', 'ruckig')
LABELS = {'bspline': 'B-spline (Eq. 26 T)', 'bspline_joint': 'B-spline (joint-limit T)',
          'piecewise': 'Piecewise poly', 'lame': 'Lame curve', 'toppra': 'TOPP-RA',
          'ruckig': 'Ruckig (chained)'}
EQUAL_LABELS = {**LABELS, 'bspline': 'B-spline'}
REPEATS = {'bspline': 200, 'bspline_joint': 30, 'piecewise': 100, 'lame': 10,
           'toppra': 15, 'ruckig': 50}


def moves(quick: bool) -> list:
    """(name, start, goal, height): the EAC and a grid of pick-and-place moves."""
    out = benchmark_moves()
    return out[:3] if quick else out


def make_move(method, start, goal, height, period, T=None, joint_T=None):  # noqa: N803
    """Make the Move of one method; the joint-limit variant is our B-spline at joint_T."""
    if method == 'bspline_joint':
        # Timed by the joint limits alone: the Cartesian limits do not apply.
        return peers.from_plan(plan(start, goal, height, None, period=period, T=joint_T,
                                    **OPTIONS), 'bspline_joint')
    return peers.move_of(method, start, goal, height, PAPER_LIMITS, period, T, **OPTIONS)


def simulate(config, move) -> dict:
    """Peak joint torque and residual vibration of a move on the simulated robot."""
    robot = config.robot
    joints = robot.joint_samples(cartesian_trajectory(move.samples()), False)
    reference = Reference.from_samples(joints)
    # The peers' own T keeps the Cartesian limits only: the joints may exceed theirs.
    record = Simulator(robot, config.simulation, reference.position[0]).execute(
        reference, limits=False)
    summary = summarize(record, robot.joint_names, config.simulation)
    return {'torque': max(summary['peak_torque'].values()), 'residual_u': summary['residual_u'],
            'residual_v': summary['residual_v'], 'clipped': summary['saturated_steps']}


def planning_time(method, start, goal, height, robot, repeats) -> tuple:
    """Median and p99 [s] of planning the move at 1 kHz, as a user of the method would."""
    if method == 'bspline_joint':
        def job():
            plan_for_robot(robot, start, goal, height, PAPER_LIMITS, policy='joint', **OPTIONS)
    elif method in ('bspline', 'piecewise', 'lame'):
        def job():
            plan(start, goal, height, PAPER_LIMITS, period=RATE, method=method, **OPTIONS)
    elif method == 'toppra':
        def job():
            reference = plan(start, goal, height, PAPER_LIMITS, period=RATE, **OPTIONS)
            peers.toppra_move(reference, PAPER_LIMITS, RATE)
    else:
        def job():
            reference = plan(start, goal, height, PAPER_LIMITS, period=RATE, **OPTIONS)
            segments = peers.ruckig_segments(reference, PAPER_LIMITS, reference.peaks[2])
            for segment in segments:
                for time in np.arange(0.0, segment.duration, RATE):
                    segment.at_time(float(time))
    return timed(job, repeats)


def run(quick: bool) -> list:
    """Every figure of every move and method."""
    config = build_config(load_values(None), 'simulator.yaml (package default)')
    robot = config.robot
    rows = []
    for name, start, goal, height in moves(quick):
        joint_T = plan_for_robot(robot, start, goal, height, PAPER_LIMITS, policy='joint',
                                 **OPTIONS).T
        row = {'move': name, 'start': start, 'goal': goal, 'height': height,
               'lambda': plan(start, goal, height, PAPER_LIMITS, **OPTIONS).lam,
               'own': {}, 'equal': {}, 'time': {}}
        methods = [m for m in OWN if m != 'lame' or start[2] == goal[2]]
        for method in methods:
            dense = make_move(method, start, goal, height, DENSE, joint_T=joint_T)
            sampled = make_move(method, start, goal, height, RATE, joint_T=joint_T)
            row['own'][method] = {**peers.figures(dense), **simulate(config, sampled)}
            repeats = max(3, REPEATS[method] // (10 if quick else 1))
            row['time'][method] = planning_time(method, start, goal, height, robot, repeats)
        t_equal = max(f['T'] for f in row['own'].values())
        row['T_equal'] = t_equal
        for method in [m for m in EQUAL if m in methods]:
            dense = make_move(method, start, goal, height, DENSE, T=t_equal)
            sampled = make_move(method, start, goal, height, RATE, T=t_equal)
            row['equal'][method] = {**peers.figures(dense), **simulate(config, sampled)}
        rows.append(row)
        print(f'{name}: done', file=sys.stderr, flush=True)
    return rows


def _table(header, lines) -> list:
    out = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    return out + ['| ' + ' | '.join(str(cell) for cell in line) + ' |' for line in lines]


def claims(rows) -> list:
    """Each claim of the issue, shown or refuted by the numbers, as markdown lines."""
    out = []
    n = len(rows)
    for key, label in (('j_max', 'peak jerk'), ('residual_u', 'residual vibration along u'),
                       ('residual_v', 'residual vibration along v')):
        # A run whose torque was clipped is invalid for vibration: it is not ranked.
        simulated = key != 'j_max'
        wins, losers, invalid = [], {}, 0
        for r in rows:
            valid = {m: f for m, f in r['equal'].items()
                     if not simulated or f['clipped'] == 0}
            invalid += len(r['equal']) - len(valid)
            if 'bspline' not in valid:
                continue
            best = min(valid, key=lambda m: valid[m][key])
            if all(valid['bspline'][key] < f[key] * (1 - 1e-9)
                   for m, f in valid.items() if m != 'bspline'):
                wins.append(r['move'])
            elif best != 'bspline':
                losers[LABELS[best]] = losers.get(LABELS[best], 0) + 1
        verdict = 'holds' if len(wins) == n else ('holds on some moves' if wins else 'fails')
        detail = ', '.join(f'{k} lower on {v}' for k, v in sorted(losers.items()))
        if simulated and invalid:
            detail += (', ' if detail else '') + f'{invalid} clipped runs not ranked'
        out.append(f'- At equal T, the lowest {label} of all methods: **{verdict}** '
                   f'({len(wins)} of {n} moves' + (f'; {detail}' if detail else '') + ').')
    for method, label in (('bspline_joint', 'joint-limit T'), ('bspline', 'Eq. 26 T')):
        ratios = [r['own'][method]['T'] / r['own']['toppra']['T'] for r in rows]
        within = sum(x <= 1.2 for x in ratios)
        verdict = 'holds' if within == n else ('holds on some moves' if within else 'fails')
        out.append(f"- With the {label}, cycle time within 20 % of TOPP-RA's: **{verdict}** "
                   f'({within} of {n} moves; T / T_TOPP-RA from {min(ratios):.2f} to '
                   f'{max(ratios):.2f}, median {float(np.median(ratios)):.2f}).')
    for peer, claim, least, digits, note in (
            ('toppra', 'Planning at least 10x faster than TOPP-RA', 10.0, 0, ''),
            ('ruckig', "Planning time no higher than Ruckig's with the same 1 kHz sampling",
             1.0, 1, '; Ruckig here is the four-segment chain sampled with `at_time`')):
        ratios = [r['time'][peer][0] / r['time']['bspline'][0] for r in rows]
        verdict = 'holds' if all(x >= least for x in ratios) else 'fails on some moves'
        out.append(f'- {claim}: **{verdict}** ({LABELS[peer]} / ours from '
                   f'{min(ratios):.{digits}f}x to {max(ratios):.{digits}f}x, median '
                   f'{float(np.median(ratios)):.{digits}f}x{note}).')
    return out


def _cell(figures, key, scale) -> str:
    """One table cell; a simulated figure of a clipped run is marked invalid."""
    text = f'{figures[key] * scale:.2f}'
    if key.startswith('residual') and figures['clipped']:
        return f'({text}, clipped)'
    return text


def markdown(rows, stamp) -> tuple:
    """(docs/comparison.md section, full docs/peers.md) as text."""
    summary = [f'Generated by `make peers` ({stamp}).', '']
    summary += claims(rows)
    header = ['move', 'lambda'] + [LABELS[m] for m in OWN]
    t_lines = [[r['move'], f'{r["lambda"]:.1f}'] + [
        f'{r["own"][m]["T"] * 1e3:.1f}' if m in r['own'] else '-' for m in OWN] for r in rows]
    summary += ['', 'Cycle time T [ms], each method with its own shortest T under '
                '[v] = 10 m/s, [a] = 160 m/s^2 (Delta joint limits for the joint-limit T):', '']
    summary += _table(header, t_lines)
    for key, unit, scale, title in (
            ('j_max', 'km/s^3', 1e-3, 'Peak jerk at equal T'),
            ('residual_u', 'm/s^2', 1.0, 'Residual vibration along u at equal T'),
            ('residual_v', 'm/s^2', 1.0, 'Residual vibration along v at equal T')):
        lines = [[r['move'], f'{r["T_equal"] * 1e3:.1f}'] + [
            _cell(r['equal'][m], key, scale) if m in r['equal'] else '-' for m in EQUAL]
            for r in rows]
        note = (' (a run whose torque the simulator clipped is shown in parentheses and not '
                'ranked)') if key.startswith('residual') else ''
        summary += ['', f'{title} [{unit}]{note}:', '']
        summary += _table(['move', 'T [ms]'] + [EQUAL_LABELS[m] for m in EQUAL], lines)
    lines = [[r['move']] + [f'{r["time"][m][0] * 1e3:.3f} / {r["time"][m][1] * 1e3:.3f}'
                            if m in r['time'] else '-' for m in OWN] for r in rows]
    summary += ['', 'Planning time at 1 kHz sampling, median / p99 [ms]:', '']
    summary += _table(['move'] + [LABELS[m] for m in OWN], lines)
    summary += ['', '![cycle time](figures/peers_cycle_time.png)',
                '![equal T](figures/peers_equal_T.png)',
                '![planning time](figures/peers_planning_time.png)', '',
                'Every figure of merit of every move (a_max, RMS jerk, peak torque, clipped '
                'steps, own T and equal T): [peers.md](peers.md).']
    full = ['# Side by side with the peers: every figure', '', f'Generated by `make peers` '
            f'({stamp}). Units: T [ms], a [m/s^2], j [m/s^3], torque [N m], residual [m/s^2]; '
            'clipped = simulator steps with a torque at its limit.', '']
    keys = ('T', 'v_max', 'a_max', 'a_rms', 'j_max', 'j_rms', 'torque', 'residual_u',
            'residual_v', 'clipped')
    for r in rows:
        for mode, title in (('own', 'own T'), ('equal', f'equal T = {r["T_equal"] * 1e3:.1f} ms')):
            full += [f'## {r["move"]} (lambda {r["lambda"]:.2f}), {title}', '']
            lines = []
            for method, f in r[mode].items():
                cells = [(LABELS if mode == 'own' else EQUAL_LABELS)[method]]
                for key in keys:
                    value = f[key] * (1e3 if key == 'T' else 1.0)
                    cells.append(f'{f[key]:d}' if key == 'clipped' else f'{value:.4g}')
                lines.append(cells)
            full += _table(['method', *keys], lines) + ['']
    return '\n'.join(summary), '\n'.join(full) + '\n'


def plots(rows, folder) -> None:
    """Draw the three PNG figures of the comparison section."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    names = [r['move'] for r in rows]
    x = np.arange(len(rows))
    figure, axis = pyplot.subplots(figsize=(11, 4))
    width = 0.8 / len(OWN)
    for i, method in enumerate(OWN):
        values = [r['own'][method]['T'] * 1e3 if method in r['own'] else np.nan for r in rows]
        axis.bar(x + (i - len(OWN) / 2 + 0.5) * width, values, width, label=LABELS[method])
    axis.set_xticks(x, names, rotation=45, ha='right')
    axis.set_ylabel('cycle time T [ms]')
    axis.legend(fontsize=8, ncol=3)
    axis.grid(True, axis='y', alpha=0.3)
    figure.tight_layout()
    figure.savefig(os.path.join(folder, 'peers_cycle_time.png'), dpi=100)
    pyplot.close(figure)
    figure, axes = pyplot.subplots(1, 3, figsize=(15, 4.5))
    for axis, (key, title) in zip(axes, (('j_max', 'peak jerk [m/s^3]'),
                                         ('residual_u', 'residual vibration u [m/s^2]'),
                                         ('residual_v', 'residual vibration v [m/s^2]'))):
        for method in EQUAL:
            values = [r['equal'][method][key] if method in r['equal'] else np.nan for r in rows]
            axis.semilogy(x, values, 'o-', label=EQUAL_LABELS[method], lw=0.8, ms=4)
        axis.set_xticks(x, names, rotation=60, ha='right', fontsize=7)
        axis.set_title(f'{title}, all at equal T')
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(folder, 'peers_equal_T.png'), dpi=100)
    pyplot.close(figure)
    figure, axis = pyplot.subplots(figsize=(11, 4))
    for method in OWN:
        values = [r['time'][method][0] * 1e3 if method in r['time'] else np.nan for r in rows]
        axis.semilogy(x, values, 'o-', label=LABELS[method], lw=0.8, ms=4)
    axis.set_xticks(x, names, rotation=45, ha='right')
    axis.set_ylabel('planning time at 1 kHz, median [ms]')
    axis.legend(fontsize=8, ncol=3)
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(os.path.join(folder, 'peers_planning_time.png'), dpi=100)
    pyplot.close(figure)


def main():
    """Run the comparison, print it and write the comparison section, docs and figures."""
    args = arguments(__doc__, 'three moves, few repeats')
    rows = run(args.quick)
    section, full = markdown(rows, stamp(ROOT, __file__))
    print(section)
    if args.no_write or args.quick:
        return
    folder = os.path.join(ROOT, 'docs', 'figures')
    os.makedirs(folder, exist_ok=True)
    plots(rows, folder)
    path = os.path.join(ROOT, 'docs', 'peers.md')
    kept = ''
    if os.path.exists(path):  # the settling section of bench_settling.py stays
        with open(path) as handle:
            content = handle.read()
        if SETTLING_BEGIN in content and SETTLING_END in content:
            kept = SETTLING_BEGIN + content.split(SETTLING_BEGIN, 1)[1].split(
                SETTLING_END, 1)[0] + SETTLING_END + '\n'
    with open(path, 'w') as handle:
        handle.write(full + ('\n' + kept if kept else ''))
    replace_between(os.path.join(ROOT, 'docs', 'comparison.md'), section, BEGIN, END)
    print(f'wrote docs/comparison.md, docs/peers.md and 3 figures in {folder}',
          file=sys.stderr)


if __name__ == '__main__':
    main()
