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


"""The ``bspline-pnp`` command-line tool over the ROS-free core.

Every subcommand prints a human-readable summary, or JSON on stdout with ``--json``
(SI units; indices normalized with b = 1, T = 1 as in the paper). Every failure is one
line on stderr: exit status 2 for bad input (arguments, values out of range, unreadable
or unwritable files, configuration), 1 when planning failed (unreachable, singular, a
joint limit); with ``--json`` it is a JSON object ``{"status", "error", "message"}`` on
stdout instead.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
import time
from typing import Sequence

from bspline_pnp.common.errors import BsplinePnpError


EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (text or JSON), exit status 2."""

    #: Whether the arguments being parsed ask for JSON (set by ``main``).
    json_errors = False

    def __init__(self, *args, **kwargs):
        """Make an argparse parser that also takes -2.7e-17 (as numpy prints it) as a number.

        argparse tells a negative number from an option by a pattern without an exponent,
        so ``--goal 0.2 -2.7e-17 -0.8`` was refused as an unknown option.
        """
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r'^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$')

    def error(self, message):
        """Report a bad argument in one line and exit with status 2."""
        _fail(self.prog, 'invalid', 'ArgumentError', message, _Parser.json_errors)
        sys.exit(EXIT_BAD_INPUT)


def _fail(prog: str, status: str, error: str, message: str, as_json: bool) -> None:
    message = ' '.join(str(message).split())  # one line
    if as_json:
        print(json.dumps({'status': status, 'error': error, 'message': message}))
    else:
        print(f'{prog}: error: {message}', file=sys.stderr)


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def _clean(value):
    """Turn NaN and inf into None, so that the JSON output is standard JSON."""
    if isinstance(value, dict):
        return {key: _clean(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(item) for item in value]
    import numpy as np
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _print(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(_clean(result), indent=2))
        return
    for key, value in result.items():
        if key == 'joints' or (key in ('moves', 'modes', 'fits') and isinstance(value, list)):
            continue
        if isinstance(value, float):
            value = f'{value:.6g}'
        print(f'{key:>20}: {value}')
    if isinstance(result.get('modes'), list):  # identify: one line per mode
        print(f'{"axis":>20}  {"f [Hz]":>9}  {"zeta":>8}  {"R^2":>8}  {"moves":>5}')
        for mode in result['modes']:
            quality = mode.get('fit_quality', {})
            print(f'{mode["axis"]:>20}  {mode["frequency"]:9.4f}  {mode["damping"]:8.4f}  '
                  f'{quality.get("r2", float("nan")):8.5f}  {mode.get("moves", 0):>5}')
    if 'joints' in result:
        print(f'{"joint":>20}  {"|qd| max":>10}  {"|qdd| max":>10}  {"|jerk| max":>11}  '
              f'{"|tau| max":>10}')
        for name, peaks in result['joints'].items():
            print(f'{name:>20}  {peaks["velocity"]:10.4g}  {peaks["acceleration"]:10.4g}  '
                  f'{peaks["jerk"]:11.4g}  {peaks["torque"]:10.4g}')
    for k, move in enumerate(result['moves'] if isinstance(result.get('moves'), list) else ()):
        print(f'move {k + 1}: {move["status"]}, T = {move.get("T", float("nan")):.4g} s, '
              f'{move.get("report", move.get("reason", ""))}')


def cmd_profile(args) -> dict:
    """Run `profile`: the indices at given k1, k2."""
    from bspline_pnp.motion.indices import compute_indices
    from bspline_pnp.motion.optimizer import shape_profile, shape_scale
    from bspline_pnp.common.errors import require_finite, require_open_unit, InvalidRequestError
    lam = require_finite('lambda', args.lam)
    if lam < 0:
        raise InvalidRequestError('lambda', lam, '[0, inf)')
    k1, k2 = require_open_unit('k1', args.k1), require_open_unit('k2', args.k2)
    eta = require_open_unit('eta', args.eta)
    indices = compute_indices(shape_profile(k1, k2, lam, eta), *shape_scale(lam))
    return {'lambda': lam, 'eta': eta, 'k1': k1, 'k2': k2, **indices.as_dict()}


def cmd_optimize(args) -> dict:
    """Run `optimize`: k1*, k2* for one lambda."""
    from bspline_pnp.motion.optimizer import optimize
    result = optimize(args.lam, args.eta, args.w_a)
    return {'lambda': result.lam, 'eta': result.eta, 'w_a': result.w_a, 'w_j': 1 - result.w_a,
            'k1': result.k1, 'k2': result.k2, 'F': result.F,
            'a_max_min': result.a_min[0], 'a_max_min_at': list(result.a_min[1:]),
            'j_max_min': result.j_min[0], 'j_max_min_at': list(result.j_min[1:]),
            **result.indices.as_dict()}


def cmd_lookup(args) -> dict:
    """Run `lookup`: k1*, k2* from a table."""
    from bspline_pnp.motion.lookup import load_table
    table = load_table(args.table)
    k1, k2 = table(args.lam, args.eta)
    return {'lambda': args.lam, 'eta': table.eta, 'k1': k1, 'k2': k2, 'table': table.source,
            'lambda_min': table.lambda_min, 'lambda_max': table.lambda_max}


def cmd_lut(args) -> dict:
    """Run `lut`: generate and write a table (nodes over [0, lambda_max], or a cubic fit)."""
    from bspline_pnp.common.errors import InvalidRequestError
    from bspline_pnp.motion import optimizer
    from bspline_pnp.motion.lookup import write_table
    command = 'bspline-pnp ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else 'bspline-pnp lut'
    if args.kind == 'nodes':
        if args.lambda_min not in (None, 0.0):
            raise InvalidRequestError('--lambda-min', args.lambda_min,
                                      '0 (a node table starts at lambda = 0)',
                                      'or use --kind cubic')
        data = optimizer.generate_node_table(
            args.eta, args.w_a, args.lambda_max or optimizer.NODE_LAMBDA_MAX,
            args.count or optimizer.NODE_COUNT, args.workers, progress=not args.json,
            command=command, checks=args.checks, source=args.source)
        summary = {'nodes': len(data['k1']), **data['check']}
    else:
        if args.lambda_min is None or args.lambda_max is None:
            raise InvalidRequestError('--lambda-min, --lambda-max', (args.lambda_min,
                                                                     args.lambda_max),
                                      'both given for a cubic fit')
        data = optimizer.generate_table(args.eta, args.w_a, args.lambda_min, args.lambda_max,
                                        args.count or 50, args.workers,
                                        progress=not args.json, command=command)
        summary = {'g1': data['g1'], 'g2': data['g2'], **data['fit_residuals']}
    write_table(data, args.out)
    return {'out': args.out, 'kind': args.kind, 'eta': data['eta'], 'w_a': data['w_a'],
            'lambda_min': data['lambda_min'], 'lambda_max': data['lambda_max'], **summary,
            'seconds': data['made_by']['seconds']}


def _headroom_argument(parser) -> None:
    from bspline_pnp.motion.shaping import SHAPINGS
    from bspline_pnp.robots.plan import TORQUE_HEADROOM
    parser.add_argument('--torque-headroom', type=_finite, default=TORQUE_HEADROOM,
                        help='fraction of each torque limit kept free for the drive feedback '
                        '(default %(default)s, as the planner node)')
    parser.add_argument('--shaping', default='none', choices=SHAPINGS,
                        help="shape the move for the robot file's modes (default none)")


def _limits(args) -> 'CartesianLimits':  # noqa: F821 - imported here, when used
    from bspline_pnp.motion.timing import CartesianLimits
    return CartesianLimits(v_max=args.vmax, a_max=args.amax, j_max=args.jmax,
                           yaw_rate_max=args.yaw_rate_max, yaw_acc_max=args.yaw_acc_max)


def cmd_plan(args) -> dict:
    """Run `plan`: one move, optionally for a robot, optionally with its samples as CSV."""
    from bspline_pnp.motion.lookup import load_table
    from bspline_pnp.motion.planner import plan
    options = {'eta': args.eta, 'period': args.period, 'method': args.method,
               'table': load_table(args.table), 'k': tuple(args.k) if args.k else None,
               'T': args.T, 'out_of_domain': args.out_of_domain}
    robot = None
    if args.robot:
        from bspline_pnp.robots.config import load_robot
        robot = load_robot(args.robot)
    began = time.perf_counter()
    if robot is None:
        if args.shaping != 'none':
            from bspline_pnp.common.errors import InvalidRequestError
            raise InvalidRequestError('--shaping', args.shaping, "'none' without --robot",
                                      'the modes come from the robot file: add --robot')
        result = plan(args.start, args.goal, args.height, _limits(args), **options)
        cartesian, joints = result, None
    else:
        from bspline_pnp.robots.plan import plan_for_robot
        result = plan_for_robot(robot, args.start, args.goal, args.height, _limits(args),
                                policy=args.policy, torque_headroom=args.torque_headroom,
                                shaping=args.shaping, **options)
        cartesian, joints = result.cartesian, result.joints
    elapsed = time.perf_counter() - began
    if args.csv:
        _write_csv(cartesian, joints, args.csv)
    out = result.summary()
    out['plan_time'] = elapsed
    return out


def _write_csv(result, joints, path: str) -> None:
    s = result.samples
    columns = [('t', s.t[:, None])]
    for name, array in (('p', s.position), ('v', s.velocity), ('a', s.acceleration),
                        ('j', s.jerk)):
        columns.append((name, array))
    columns += [('yaw', s.yaw[:, None]), ('yaw_rate', s.yaw_rate[:, None]),
                ('yaw_acc', s.yaw_acceleration[:, None]), ('yaw_jerk', s.yaw_jerk[:, None])]
    header = []
    for name, array in columns:
        header += [name] if array.shape[1] == 1 else [f'{name}{axis}' for axis in 'xyz']
    if joints is not None:
        for prefix, array in (('q', joints.position), ('qd', joints.velocity),
                              ('qdd', joints.acceleration), ('qddd', joints.jerk),
                              ('tau', joints.effort)):
            columns.append((prefix, array))
            header += [f'{prefix}_{name}' for name in joints.names]
    import numpy as np
    table = np.hstack([array for _, array in columns])
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(table.tolist())


def _pose_values(name: str, values) -> list:
    from bspline_pnp.common.errors import InvalidRequestError
    if len(values) not in (3, 4):
        raise InvalidRequestError(f'{name} size', len(values), '3 (x y z) or 4 (x y z yaw)')
    return list(values)


def _namespace(text: str) -> str:
    from bspline_pnp.common.errors import InvalidRequestError
    parts = [part for part in text.split('/') if part]
    if text and (not parts or not all(part.replace('_', 'a').isalnum()
                                      and not part[0].isdigit() for part in parts)):
        raise InvalidRequestError('namespace', text, "'' or /name[/name...] with names of "
                                  'letters, digits and _ not starting with a digit')
    return '/' + '/'.join(parts) if parts else ''


def cmd_call(args) -> dict:
    """Run `call`: requests to the running /plan_pick_place service, one per --goal."""
    from bspline_pnp.ros.client import call
    from bspline_pnp.common.errors import require_positive
    timeout = require_positive('timeout', args.timeout)
    start = _pose_values('start', args.start) if args.start else None
    goals = [_pose_values('goal', goal) for goal in args.goal]
    return call(start, goals, timeout, args.frame, _namespace(args.namespace))


def cmd_bringup(args) -> dict:
    """Run `bringup`: the package's nodes as processes until SIGINT or SIGTERM."""
    from bspline_pnp.ros.bringup import bringup
    return {'status': 'stopped',
            'exit_status': bringup(args.planner_config, args.simulator_config, args.record,
                                   namespace=_namespace(args.namespace),
                                   trajectory_topic=args.trajectory_topic,
                                   stopping=args.early_stop,
                                   simulator=not args.no_simulator)}


def _simulator_config(args):
    from bspline_pnp.simulation.settings import build_config, load_values
    values = load_values(args.config)
    if args.robot:
        values['robot'] = args.robot
    return build_config(values, args.config or 'simulator.yaml (package default)')


def cmd_simulate(args) -> dict:
    """Run `simulate`: plan one move and run it through the closed-loop simulator."""
    from bspline_pnp.simulation.vibration import simulate_move
    config = _simulator_config(args)
    plan, record, summary = simulate_move(
        config, args.trajectory, args.T,
        _pose_values('start', args.start) if args.start else None,
        _pose_values('goal', args.goal) if args.goal else None, args.height, _limits(args),
        args.torque_headroom, args.shaping)
    if args.bag:
        from bspline_pnp.tools.offline_bag import write_run
        summary['bag'] = args.bag
        summary['bag_messages'] = write_run(args.bag, config.robot, plan, record, summary,
                                            args.accel_noise, args.seed)
    return summary


def cmd_identify(args) -> dict:
    """Run `identify`: the modes from the residual vibration in a bag."""
    from bspline_pnp.tools.identify import identify, write_robot
    result = identify(args.bag, args.topic, args.vertical)
    if args.write_robot:
        result['robot_file'] = write_robot(args.robot, result['modes'], args.write_robot)
    return result


def cmd_vibration(args) -> dict:
    """Run `vibration`: the paper's Table 3 comparison and the modal-frequency sweep."""
    from bspline_pnp.simulation.vibration import compare_trajectories, plot, table_text
    result = compare_trajectories(_simulator_config(args), args.T)
    paths = plot(result, args.out) if args.out else []
    if not args.json:
        print(table_text(result))
        for path in paths:
            print(f'wrote {path}')
        return {}
    return {'T': result['T'], 'robot': result['robot'], 'figures': paths,
            **{m: {k: v for k, v in d.items() if k not in ('t', 'end_effector', 'torque')}
               for m, d in result['methods'].items()}, 'frequencies': result['frequencies'],
            'equal': result['equal']}


def cmd_record(args) -> dict:
    """Run `record`: record topics into a bag until SIGINT or SIGTERM."""
    from bspline_pnp.ros.recorder_node import DEFAULT_TOPICS, namespaced, record
    from bspline_pnp.common.errors import RecordingError
    topics = namespaced(args.topics or DEFAULT_TOPICS, _namespace(args.namespace))
    run = record(args.out, topics)
    if run.status:
        raise RecordingError('the recorder could not start (the reason is above)', args.out)
    if run.failure is not None:
        raise RecordingError(run.failure, args.out)
    return {'out': args.out, 'messages': sum(run.counts.values()), 'counts': run.counts,
            'lost': run.lost}


def cmd_plot(args) -> dict:
    """Run `plot`: the paper's figures from a bag, or the trajectory figures without one."""
    from bspline_pnp.tools import figures
    import os
    if args.bag is not None and not os.path.isdir(args.bag):
        from bspline_pnp.common.errors import InvalidRequestError
        raise InvalidRequestError('bag', args.bag, 'an existing bag folder')
    paths = (figures.bag_figures(args.bag, args.out) if args.bag
             else figures.trajectory_figures(args.out, args.robot, args.T))
    return {'figures': paths}


def cmd_reproduce(args) -> dict:
    """Run `reproduce`: the paper's figures side by side with ours."""
    from bspline_pnp.tools.reproduce import reproduce
    result = reproduce(print_table=not args.json, workers=args.workers)
    return result if args.json else {}


def cmd_warm_up(args) -> dict:
    """Run `warm-up`: load, or compile once and cache, the compiled kernels."""
    from bspline_pnp.robots import kernels
    from bspline_pnp.robots.config import load_robot
    from bspline_pnp.ros import conversions
    names = args.robot or ['delta', 'scara']
    seconds = {name: round(kernels.warm_up(load_robot(name)), 3) for name in names}
    began = time.perf_counter()
    conversions.warm_up()  # the planner node's message writers
    return {'robots': names, 'seconds': seconds,
            'message_writers_seconds': round(time.perf_counter() - began, 3),
            'note': 'the first run after an install compiles (about '
                    f'{kernels.FIRST_START["delta"]:.0f} s for the Delta, '
                    f'{kernels.FIRST_START["serial"]:.0f} s with a serial arm, on 2 cores); '
                    'later runs load the cache'}


def cmd_docs(args) -> dict:
    """Run `docs`: rewrite the generated parts of docs/ (or, with --check, compare them)."""
    from bspline_pnp.common.errors import InvalidRequestError
    from bspline_pnp.tools.docs import update
    import os
    if not os.path.isdir(args.folder):
        raise InvalidRequestError('--folder', args.folder, 'the docs/ folder of a checkout')
    stale = update(args.folder, check=args.check)
    if args.check and stale:
        raise InvalidRequestError('stale generated parts', stale,
                                  'none: run bspline-pnp docs to regenerate them')
    return {'folder': args.folder, 'updated' if not args.check else 'stale': stale}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of every subcommand."""
    parser = _Parser(prog='bspline-pnp', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)

    def add(name, function, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument('--json', action='store_true', help='machine-readable output')
        p.set_defaults(function=function)
        return p

    p = add('profile', cmd_profile, 'indices of Eqs. 18-19 of the B-spline profile')
    p.add_argument('--k1', type=_finite, required=True)
    p.add_argument('--k2', type=_finite, required=True)
    p.add_argument('--lambda', dest='lam', type=_finite, required=True)
    p.add_argument('--eta', type=_finite, default=0.5)

    p = add('optimize', cmd_optimize, 'optimal k1*, k2* of Eqs. 20-22 for one lambda')
    p.add_argument('--lambda', dest='lam', type=_finite, required=True)
    p.add_argument('--eta', type=_finite, default=0.5)
    p.add_argument('--w-a', dest='w_a', type=_finite, default=0.5)

    p = add('lookup', cmd_lookup, 'k1*, k2* from a look-up table (default: the paper)')
    p.add_argument('--lambda', dest='lam', type=_finite, required=True)
    p.add_argument('--eta', type=_finite, default=None, help='check against the table eta')
    p.add_argument('--table', default=None,
                   help="'default' (lambda 0-1000), 'paper' (Table 2), a name in config/ or "
                   'a file')

    p = add('lut', cmd_lut, 'generate a look-up table file (nodes from lambda = 0, or a '
            'cubic fit as Eq. 23)')
    p.add_argument('--kind', choices=('nodes', 'cubic'), default='nodes',
                   help='nodes: optimum at nodes in ln(1 + lambda) from 0 to --lambda-max, '
                   'checked between them (default); cubic: the Eq. 23 fit over '
                   '[--lambda-min, --lambda-max]')
    p.add_argument('--eta', type=_finite, default=0.5)
    p.add_argument('--w-a', dest='w_a', type=_finite, default=0.5)
    p.add_argument('--lambda-min', type=_finite, default=None)
    p.add_argument('--lambda-max', type=_finite, default=None,
                   help='default for nodes: 1000 (a 2 m move at 2 mm clearance)')
    p.add_argument('--count', type=int, default=None,
                   help='nodes (default 240) or optimized lambdas of a cubic (default 50)')
    p.add_argument('--checks', type=int, default=3,
                   help='nodes: fresh optimizations per interval to measure the loss of F')
    p.add_argument('--source', default='generated',
                   help="nodes: the table's name in plan reports (k_source)")
    p.add_argument('--workers', type=int, default=None)
    p.add_argument('--out', required=True)

    p = add('plan', cmd_plan, 'plan one pick-and-place move')
    p.add_argument('--start', type=_finite, nargs='+', required=True, metavar='X Y Z [YAW]')
    p.add_argument('--goal', type=_finite, nargs='+', required=True, metavar='X Y Z [YAW]')
    p.add_argument('--height', type=_finite, required=True, help='clearance [m]')
    p.add_argument('--eta', type=_finite, default=0.5)
    p.add_argument('--vmax', type=_finite, default=10.0, help='[v] [m/s]')
    p.add_argument('--amax', type=_finite, default=160.0, help='[a] [m/s^2]')
    p.add_argument('--jmax', type=_finite, default=None, help='[j] [m/s^3]')
    p.add_argument('--yaw-rate-max', type=_finite, default=None, help='[rad/s]')
    p.add_argument('--yaw-acc-max', type=_finite, default=None, help='[rad/s^2]')
    p.add_argument('--period', type=_finite, default=1e-3, help='sample period [s]')
    p.add_argument('--method', default='bspline', choices=('bspline', 'piecewise', 'lame'))
    p.add_argument('--table', default=None, help="as for lookup (default: 'default')")
    p.add_argument('--k', type=_finite, nargs=2, default=None, metavar=('K1', 'K2'))
    p.add_argument('--T', type=_finite, default=None, help='cycle time to use [s]')
    p.add_argument('--out-of-domain', default='error', choices=('error', 'optimize'))
    p.add_argument('--csv', default=None, help='write the samples to this CSV file')
    p.add_argument('--robot', default=None, metavar='CONFIG',
                   help="joint trajectory for a robot: 'delta', 'scara' or a robot YAML file")
    _headroom_argument(p)
    p.add_argument('--policy', default='both', choices=('paper', 'joint', 'both'),
                   help='with --robot: T from Eq. 26, from the joint limits, or the larger')

    p = add('call', cmd_call, 'call the running /plan_pick_place service, once per --goal')
    p.add_argument('--start', type=_finite, nargs='+', default=None, metavar='X Y Z [YAW]',
                   help="default: from the robot's current state")
    p.add_argument('--goal', type=_finite, nargs='+', required=True, action='append',
                   metavar='X Y Z [YAW]', help='repeat for a sequence, each from where the '
                   'last one ends')
    p.add_argument('--timeout', type=_finite, default=5.0, help='[s]')
    p.add_argument('--frame', default='', help="frame_id of the poses (default '')")
    p.add_argument('--namespace', default='', help='namespace of the cell, e.g. /cell1')

    p = add('bringup', cmd_bringup, 'start the planner and simulator nodes as processes')
    p.add_argument('--planner-config', default=None, help='planner file (default: the '
                   "package's config/planner.yaml)")
    p.add_argument('--simulator-config', default=None, help='simulator file (default: the '
                   "package's config/simulator.yaml)")
    p.add_argument('--record', default=None, metavar='DIR', help='also record a bag into DIR')
    p.add_argument('--namespace', default='', help='namespace of the nodes, e.g. /cell1')
    p.add_argument('--trajectory-topic', default=None, metavar='TOPIC',
                   help='remap joint_trajectory, e.g. '
                   '/joint_trajectory_controller/joint_trajectory')
    p.add_argument('--no-simulator', action='store_true',
                   help="start no simulator: the robot's driver publishes joint_states and "
                   'executes the trajectory topic')

    p = add('simulate', cmd_simulate, 'plan a move and run it through the closed-loop '
            'simulator (no ROS)')
    p.add_argument('--robot', default=None, help="'delta', 'scara' or a robot file")
    p.add_argument('--config', default=None, help="simulator file (default: the package's)")
    p.add_argument('--trajectory', default='bspline', choices=('bspline', 'piecewise', 'lame'))
    _headroom_argument(p)
    p.add_argument('--bag', default=None, metavar='DIR',
                   help='also write the run as a rosbag2 bag (MCAP) into DIR, without DDS')
    p.add_argument('--accel-noise', type=_finite, default=0.0, metavar='RMS',
                   help='accelerometer noise in the bag, rms per component [m/s^2]')
    p.add_argument('--seed', type=int, default=0, help='seed of the accelerometer noise')
    p.add_argument('--T', type=_finite, default=None,
                   help='cycle time [s]; default: Eq. 26 or the joint limits')
    p.add_argument('--start', type=_finite, nargs='+', default=None, metavar='X Y Z [YAW]')
    p.add_argument('--goal', type=_finite, nargs='+', default=None, metavar='X Y Z [YAW]')
    p.add_argument('--height', type=_finite, default=None, help='clearance [m]')
    p.add_argument('--vmax', type=_finite, default=10.0, help='[v] [m/s]')
    p.add_argument('--amax', type=_finite, default=160.0, help='[a] [m/s^2]')
    p.add_argument('--jmax', type=_finite, default=None, help='[j] [m/s^3]')
    p.add_argument('--yaw-rate-max', type=_finite, default=None, help='[rad/s]')
    p.add_argument('--yaw-acc-max', type=_finite, default=None, help='[rad/s^2]')

    p = add('record', cmd_record, 'record topics into a rosbag2 bag (MCAP) until SIGINT/SIGTERM')
    p.add_argument('--out', required=True, help='bag folder to create')
    p.add_argument('--topics', nargs='+', default=None, help='topics, relative ones in the '
                   'namespace (default: the trajectory, joint states, path, diagnostics, '
                   'end-effector acceleration)')
    p.add_argument('--namespace', default='', help='namespace of the cell whose topics to '
                   'record, e.g. /cell1')

    p = add('identify', cmd_identify, 'fit the modes (frequency, damping) of the residual '
            'vibration after the moves in a bag')
    p.add_argument('bag', help='bag folder with AccelStamped or Imu messages')
    p.add_argument('--topic', default=None, help='acceleration topic (default: found by type)')
    p.add_argument('--vertical', nargs=3, type=_finite, default=None, metavar=('X', 'Y', 'Z'),
                   help='the vertical in the sensor frame (default: from gravity at rest)')
    p.add_argument('--write-robot', default=None, metavar='FILE',
                   help='write a copy of the robot file with the identified modes')
    p.add_argument('--robot', default='delta', help='the robot file to copy (default delta)')

    p = add('plot', cmd_plot, "the paper's figures as PNG: from a bag (Figs. 9, 10, 12, 13) "
            'or, without one, of the planned trajectories (Figs. 5, 9, 10)')
    p.add_argument('bag', nargs='?', default=None, help='bag folder')
    p.add_argument('--out', required=True, help='folder for the PNG files')
    p.add_argument('--robot', default='delta', help='without a bag: the robot')
    p.add_argument('--T', type=_finite, default=0.25, help='without a bag: cycle time [s]')

    p = add('vibration', cmd_vibration, "the paper's residual-vibration comparison (Table 3) "
            'and a sweep over the modal frequency')
    p.add_argument('--robot', default=None)
    p.add_argument('--config', default=None)
    p.add_argument('--T', type=_finite, default=0.25, help='cycle time [s] (paper: 0.25)')
    p.add_argument('--out', default=None, help='folder for the PNG figures')

    p = add('reproduce', cmd_reproduce, "the paper's Tables 1 and 2 and cycle times, side by side")
    p.add_argument('--workers', type=int, default=None)
    p = add('warm-up', cmd_warm_up, 'compile (once after an install) and cache the kernels '
            'that plans and the simulator use, so that no first start waits for them')
    p.add_argument('--robot', action='append', default=None, metavar='CONFIG',
                   help="'delta', 'scara' or a robot file (repeatable; default both)")
    p = add('docs', cmd_docs, 'rewrite the parts of docs/ and the README beside it that are '
            'generated from the code (node parameters, this reference, tables and the '
            'figures quoted in the prose); --check only compares')
    p.add_argument('--check', action='store_true', help='fail (exit 2) if any part is stale')
    p.add_argument('--folder', default='docs', help='the docs folder (default ./docs)')
    return parser


def _note_stop_signals() -> list:
    """Note SIGINT and SIGTERM in a list from now on (bringup's own handlers do the same)."""
    import signal
    stopping: list = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, frame: stopping.append(number))
    return stopping


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``bspline-pnp``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # Building the parser imports the planner (a second or more): a stop signal that
    # bring-up gets meanwhile must stop it cleanly, not end it with a traceback or -15.
    stopping = _note_stop_signals() if argv[:1] == ['bringup'] else None
    from bspline_pnp.common.errors import ConfigurationError, InvalidRequestError
    parser = build_parser()
    _Parser.json_errors = '--json' in argv
    args = parser.parse_args(argv)
    args.early_stop = stopping
    prog = f'bspline-pnp {args.command}'
    try:
        result = args.function(args)
    except (InvalidRequestError, ConfigurationError, OSError, ValueError) as error:
        _fail(prog, 'invalid', type(error).__name__, error, args.json)
        return EXIT_BAD_INPUT
    except BsplinePnpError as error:
        _fail(prog, 'failed', type(error).__name__, error, args.json)
        return EXIT_FAILED
    _print(result, args.json)
    if args.command == 'call':
        return {'planned': 0, 'executed': 0, 'failed': 1, 'timeout': 3}.get(result['status'], 4)
    if args.command == 'bringup':
        return result['exit_status']
    return 0


if __name__ == '__main__':
    sys.exit(main())
