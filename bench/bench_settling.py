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

"""Arriving settled: shaped plans against the peers; regenerates the docs/shaping.md section.

Runs ``bspline_pnp.tools.settling`` on the 16 moves of the peers benchmark (the EAC and
15 more) on the default Delta: our B-spline unshaped and shaped (ZV, ZVD, EI) for the
robot file's modes, the Piecewise poly, the Lame curve, TOPP-RA and chained Ruckig, each
at its own torque-feasible T, and the peers shaped alike (ZVD); then plants whose modes
are off by -30 % to +30 %; then the planning cost of a shaped plan against an unshaped one
in the same process. Writes the docs/shaping.md section between the settling markers, the same
section in docs/peers.md, and docs/figures/settling_*.png. Usage: ``make settling`` (or
``python bench/bench_settling.py [--quick] [--no-write]``).
"""

from dataclasses import replace
import functools
import os
import sys
import time

from benchtools import arguments, replace_between, stamp
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.shaping import shapers_for
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.plan import plan_for_robot
from bspline_pnp.simulation.settings import build_config, load_values
from bspline_pnp.tools import peers as peers_module, settling
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN, END = '<!-- settling:begin -->', '<!-- settling:end -->'
SHAPED = 'bspline+zvd'  # "the shaped B-spline" of the claims: the most robust shaper
ERRORS = (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)
LABELS = {'bspline': 'B-spline', 'bspline+zv': 'B-spline ZV', 'bspline+zvd': 'B-spline ZVD',
          'bspline+ei': 'B-spline EI', 'piecewise': 'Piecewise', 'lame': 'Lame',
          'toppra': 'TOPP-RA', 'ruckig': 'Ruckig', 'piecewise+zvd': 'Piecewise ZVD',
          'lame+zvd': 'Lame ZVD', 'toppra+zvd': 'TOPP-RA ZVD', 'ruckig+zvd': 'Ruckig ZVD'}
ORDER = list(LABELS)


def run(quick: bool) -> dict:
    """Every run of the study."""
    config = build_config(load_values(None), 'simulator.yaml (package default)')
    robot = config.robot
    moves = settling.benchmark_moves()[:3] if quick else settling.benchmark_moves()
    plants = settling.off_plants(robot, (-0.1, 0.1))
    rows = []
    for name, start, goal, height in moves:
        row = {'move': name, 'methods': {}}
        for method, move in settling.own_moves(robot, start, goal, height, 'zvd').items():
            row['methods'][method] = settling.simulate(config, move, plants)
        rows.append(row)
        print(f'{name}: done', file=sys.stderr, flush=True)
    sweep = settling.frequency_errors(config, ERRORS)
    return {'rows': rows, 'sweep': sweep, 'cost': cost(robot), 'modes': robot.modes,
            'slow_loop': slow_loop(config, moves)}


def cost(robot, rounds: int = 60) -> dict:
    """Planning time of the EAC at 1 kHz, shaped against unshaped, in this process.

    The kinds take turns in every round (so that a slower stretch of the machine falls on
    all of them alike); each one's median over the rounds.
    """
    move = robot.reference_move
    args = (move['start'], move['goal'], move['height'], PAPER_LIMITS)
    calls = {}
    for kind in ('none', 'zv', 'zvd', 'ei'):
        shapers = shapers_for(kind, robot.modes)
        calls[('plan', kind)] = functools.partial(plan, *args, shapers=shapers)
        calls[('robot', kind)] = functools.partial(plan_for_robot, robot, *args, shaping=kind)
    times = {key: [] for key in calls}
    for call in calls.values():
        call()  # warm-up
    for _ in range(rounds):
        for key, call in calls.items():
            for _ in range(4 if key[0] == 'plan' else 1):
                began = time.perf_counter()
                call()
                times[key].append(time.perf_counter() - began)
    return {key: float(np.median(values)) for key, values in times.items()}


def slow_loop(config, moves) -> list:
    """ZVD against unshaped on the nominal plant with the drive's loop at 1 kHz (servo = dt)."""
    settings = replace(config.simulation, servo_period=config.simulation.dt)
    slow = replace(config, simulation=settings)
    ratios = []
    for name, start, goal, height in moves:
        runs = [settling.simulate(slow, peers_module.from_plan(plan_for_robot(
            config.robot, start, goal, height, PAPER_LIMITS, period=settling.PERIOD,
            shaping=kind, **settling.OPTIONS).cartesian)) for kind in ('none', 'zvd')]
        ratios.append((runs[1]['residual_u'] / runs[0]['residual_u'],
                       runs[1]['residual_v'] / runs[0]['residual_v']))
    return ratios


def _ms(value) -> str:
    return '-' if value is None else f'{value * 1e3:.0f}'


def claims(result) -> list:
    """Each target of the issue, with the verdict the numbers give."""
    rows = result['rows']
    n = len(rows)
    out = []
    for kind in ('zv', 'zvd', 'ei'):
        key = f'bspline+{kind}'
        ratios = [(r['methods'][key]['residual_u'] / r['methods']['bspline']['residual_u'],
                   r['methods'][key]['residual_v'] / r['methods']['bspline']['residual_v'])
                  for r in rows]
        held = sum(u <= 0.03 and v <= 0.03 for u, v in ratios)
        worst = np.max(ratios, axis=0)
        out.append(f'- Nominal plant, {kind.upper()}: residual vibration <= 3 % of the unshaped '
                   f"B-spline's on both axes on **{held} of {n}** moves (largest ratio "
                   f'u {worst[0]:.1%}, v {worst[1]:.1%}; median u '
                   f'{np.median([r[0] for r in ratios]):.1%}, v '
                   f'{np.median([r[1] for r in ratios]):.1%}).')
    for kind in ('zvd', 'ei'):
        key = f'bspline+{kind}'
        ratios = []
        for r in rows:
            base = r['methods']['bspline']['plants']
            for (u, v), (bu, bv) in zip(r['methods'][key]['plants'], base):
                ratios.append(max(u / bu, v / bv))
        held = sum(x <= 0.30 for x in ratios)
        out.append(f'- Plant modes 10 % off (both directions), {kind.upper()}: residual '
                   f'<= 30 % of the unshaped on the same plant in **{held} of {len(ratios)}** '
                   f'cases (largest {max(ratios):.1%}, median {np.median(ratios):.1%}).')
    ratios = result['slow_loop']
    worst = np.max(ratios, axis=0)
    held = sum(u <= 0.03 and v <= 0.03 for u, v in ratios)
    out.append(f"- The same, ZVD, with the drive's loop closed at the control rate "
               f'(servo_period = dt = 1 ms, torque held over 1 ms): <= 3 % on **{held} of '
               f'{len(ratios)}** moves (largest ratio u {worst[0]:.1%}, v {worst[1]:.1%}): '
               'the held torque leaks what the shaping cancels.')
    lowest = min(m.frequency for m in result['modes'])
    for kind in ('zv', 'zvd'):
        delays = [r['methods'][f'bspline+{kind}']['T'] - r['methods']['bspline']['T']
                  for r in rows]
        shaper = shapers_for(kind, result['modes'])
        delay = max(s.delay for s in shaper) * lowest
        out.append(f'- Shaper time cost, {kind.upper()}: shaper delay {delay:.3f} periods of '
                   f"the lowest mode ({lowest:g} Hz); the plan's T changed by "
                   f'{min(delays) * lowest:+.2f} to {max(delays) * lowest:+.2f} periods '
                   "(less than the delay: the shaped move's peaks are lower, so its "
                   'unshaped part is retimed shorter).')
    peers = ('piecewise', 'lame', 'toppra', 'ruckig')
    wins, invalid = 0, 0
    for r in rows:
        ours = r['methods'][SHAPED]['settle_time']
        others = [r['methods'][m] for m in peers if m in r['methods']]
        invalid += sum(not f['valid'] for f in others)
        if ours is not None and all(f['settle_time'] is None or ours < f['settle_time']
                                    for f in others if f['valid']):
            wins += 1
    out.append(f'- Time to settle: the ZVD-shaped B-spline is the shortest of all methods '
               f'(Piecewise, Lame, TOPP-RA, chained Ruckig, each at its own torque-feasible '
               f'T) on **{wins} of {n}** moves' + (f'; {invalid} clipped runs not ranked'
                                                   if invalid else '') + '.')
    wins = 0
    losers = {}
    for r in rows:
        ours = r['methods'][SHAPED]['settle_time']
        others = {m: r['methods'][f'{m}+zvd'] for m in peers if f'{m}+zvd' in r['methods']}
        better = [m for m, f in others.items() if f['valid'] and f['settle_time'] is not None
                  and (ours is None or f['settle_time'] <= ours)]
        if not better:
            wins += 1
        for m in better:
            losers[LABELS[m + '+zvd']] = losers.get(LABELS[m + '+zvd'], 0) + 1
    detail = ', '.join(f'{k} as short or shorter on {v}' for k, v in sorted(losers.items()))
    out.append(f'- With the same ZVD shaper on the peers, the shaped B-spline settles first '
               f'on **{wins} of {n}** moves ({detail}).')
    c = result['cost']
    for level, label in (('plan', 'Cartesian plan (`motion.planner.plan`)'),
                         ('robot', 'robot plan (`plan_for_robot`, joint-limit T)')):
        ratios = ', '.join(f'{k.upper()} {c[(level, k)] / c[(level, "none")]:.2f}x'
                           for k in ('zv', 'zvd', 'ei'))
        out.append(f'- Planning cost of the EAC at 1 kHz, {label}: unshaped '
                   f'{c[(level, "none")] * 1e3:.2f} ms; shaped {ratios} (medians, one '
                   'process, the kinds in turn).')
    return out


def markdown(result, stamp) -> str:
    """Write the section as markdown."""
    rows = result['rows']
    lines = [f"Generated by `make settling` ({stamp}); plant = the robot file's modes "
             '(horizontal 20 Hz, vertical 30 Hz, zeta 0.03) unless said.', '']
    lines += claims(result)
    methods = [m for m in ORDER if any(m in r['methods'] for r in rows)]
    header = ['move'] + [LABELS[m] for m in methods]
    table = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for r in rows:
        cells = [r['move']]
        for m in methods:
            f = r['methods'].get(m)
            if f is None:
                cells.append('-')
                continue
            text = f'{f["T"] * 1e3:.0f} / {_ms(f["settle_time"])}'
            cells.append(text if f['valid'] else f'({text}, clipped)')
        table.append('| ' + ' | '.join(cells) + ' |')
    lines += ['', 'T / time to settle [ms] of each method at its own torque-feasible T '
              '("-" in the second place: not settled within the 2 s window):', ''] + table
    header = ['move'] + [LABELS[m] for m in methods]
    table = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for r in rows:
        table.append('| ' + ' | '.join([r['move']] + [
            f'{r["methods"][m]["residual_u"]:.2f} / {r["methods"][m]["residual_v"]:.2f}'
            if m in r['methods'] else '-' for m in methods]) + ' |')
    lines += ['', 'Residual vibration u / v [m/s^2] (largest |end-effector acceleration| in '
              'the 2 s after the move):', ''] + table
    sweep = result['sweep']
    base = sweep['methods']['none']['plants']
    header = ['shaper', 'T [ms]'] + [f'{e:+.0%}' for e in sweep['errors']]
    table = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for kind, data in sweep['methods'].items():
        cells = [kind, f'{data["T"] * 1e3:.1f}'] + [
            f'{u / bu:.1%} / {v / bv:.1%}' for (u, v), (bu, bv) in zip(data['plants'], base)]
        table.append('| ' + ' | '.join(cells) + ' |')
    lines += ['', f'{sweep["move"]}: residual vibration u / v relative to the unshaped '
              "B-spline on the same plant, against the error of the plant's mode "
              "frequencies (the plan uses the robot file's):", ''] + table
    lines += ['', '![frequency error](figures/settling_frequency_error.png)',
              '![time to settle](figures/settling_time.png)']
    return '\n'.join(lines)


def plots(result, folder) -> None:
    """Draw the two figures."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    sweep = result['sweep']
    base = np.array(sweep['methods']['none']['plants'])
    figure, axes = pyplot.subplots(1, 2, figsize=(10, 4), sharey=True)
    for kind, data in sweep['methods'].items():
        if kind == 'none':
            continue
        ratio = np.array(data['plants']) / base
        for axis in range(2):
            axes[axis].semilogy(np.array(sweep['errors']) * 100, ratio[:, axis] * 100, 'o-',
                                label=kind.upper())
    for axis, name in enumerate(('u (horizontal)', 'v (vertical)')):
        axes[axis].set_xlabel('plant mode frequency error [%]')
        axes[axis].set_title(f'residual along {name}')
        axes[axis].grid(True, which='both', alpha=0.3)
    axes[0].set_ylabel('residual vibration / unshaped [%]')
    axes[0].legend()
    figure.suptitle(f'{sweep["move"]} on the default Delta: shaped for the file\'s modes')
    figure.tight_layout()
    figure.savefig(os.path.join(folder, 'settling_frequency_error.png'), dpi=100)
    pyplot.close(figure)
    rows = result['rows']
    figure, axis = pyplot.subplots(figsize=(11, 4.5))
    methods = [m for m in ORDER if any(m in r['methods'] for r in rows)]
    x = np.arange(len(rows))
    for k, m in enumerate(methods):
        values = [r['methods'][m]['settle_time'] if m in r['methods']
                  and r['methods'][m]['settle_time'] is not None else np.nan for r in rows]
        axis.plot(x + (k - len(methods) / 2) * 0.05, np.array(values) * 1e3,
                  'o' if '+' not in m else 's', ms=4, label=LABELS[m])
    axis.set_xticks(x, [r['move'] for r in rows], rotation=45, ha='right', fontsize=8)
    axis.set_ylabel('time to settle [ms]')
    axis.legend(fontsize=7, ncol=4)
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(os.path.join(folder, 'settling_time.png'), dpi=100)
    pyplot.close(figure)


def main():
    """Run the study, print it, write the docs sections and the figures."""
    args = arguments(__doc__, 'three moves')
    result = run(args.quick)
    section = markdown(result, stamp(ROOT, __file__))
    print(section)
    if args.no_write or args.quick:
        return
    folder = os.path.join(ROOT, 'docs', 'figures')
    os.makedirs(folder, exist_ok=True)
    plots(result, folder)
    replace_between(os.path.join(ROOT, 'docs', 'shaping.md'), section, BEGIN, END)
    replace_between(os.path.join(ROOT, 'docs', 'peers.md'), '## Arriving settled\n\n' + section,
                    BEGIN, END, create=True)
    print(f'wrote docs/shaping.md, docs/peers.md and 2 figures in {folder}', file=sys.stderr)


if __name__ == '__main__':
    main()
