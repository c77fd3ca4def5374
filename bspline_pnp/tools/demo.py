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

"""The end-to-end demo of ``make demo``: planner, simulator and recorder, five moves.

Starts the planner, the simulator (default Delta, real time) and the recorder as
processes, asks /plan_pick_place for a move from the home pose to the EAC's pick point,
the paper's EAC, and a move between different pick and place heights with a tool turn;
waits for each to be executed in simulation; then runs a 10-move pick-and-place cycle
one move at a time and back to back; stops everything cleanly; prints the planner's and
the simulator's figures; and leaves the bag and the PNG figures (from the bag, and of the
planned trajectories) in ``demo_output/<time>/``. Exit status 1 if anything failed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros import conversions
from bspline_pnp.ros.client import PlanClient, pose_message
from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def _simulated(reports) -> list:
    """Return the simulator's reports among those heard."""
    return [s for s in reports if conversions.is_report(s, conversions.SIMULATOR_DIAGNOSTIC)]


def _moves():
    robot = load_robot('delta')
    home, _ = robot.forward_kinematics(robot.home[None])
    eac_start, eac_goal = (-0.35, 0.0, -0.8), (0.35, 0.0, -0.8)
    turned = (-0.25, 0.15, -0.75, 0.5)
    short = (-0.15, 0.15, -0.75, 0.5)
    return (('home to pick', tuple(float(v) for v in home[0]), eac_start),
            ('EAC (b = 0.7 m, h = 0.025 m)', eac_start, eac_goal),
            ('different heights, tool turn', eac_goal, turned),
            ('short (10 cm)', turned, short),  # lambda 4 and 0: below the paper's table
            ('vertical only (5 cm down)', short, (-0.15, 0.15, -0.8, 0.5)))


#: A pick-and-place cycle of the demo and of bench/bench_cycle.py: pick, place, pick, ...
PICK, PLACE, OTHER = (-0.3, 0.0, -0.8), (0.3, 0.1, -0.8), (0.0, -0.25, -0.85)
CYCLE = (PICK, PLACE, PICK, OTHER, PICK, PLACE, PICK, OTHER, PICK, PLACE)
#: The gripper's time at each pick and place in the cycle [s] (the planner's dwell).
DWELL = 0.1


def run_cycle(client: PlanClient, goals, back_to_back: bool, timeout: float = 20.0) -> dict:
    """Run moves to ``goals`` from the robot's state; time them to the last outcome.

    Back to back: every request at once (the planner queues each on the one before, the
    planner's dwell apart); else one at a time, each sent once the one before is reported
    executed and the gripper has had its ``DWELL`` (as a client that waits for the robot
    does). Returns the wall time from the first request to the last outcome [s], the
    outcomes and the planned durations.
    """
    began = time.monotonic()
    requests = [(pose_message(None), pose_message(goal)) for goal in goals]
    batches = [requests] if back_to_back else [[r] for r in requests]
    moves = []
    for k, batch in enumerate(batches):
        if k and not back_to_back:  # the gripper at the pick or place
            client.spin_until(lambda: False, time.monotonic() + DWELL)
        answered = client.call_all(batch, timeout)
        for move in answered:
            found = None
            if 'plan_id' in move:  # planned, and its report heard
                found = client.wait_for_outcome(int(move['plan_id']),
                                                time.monotonic() + timeout)
            move['outcome'] = found[0] if found else move['status']
        moves += answered
    return {'time': time.monotonic() - began, 'outcomes': [m['outcome'] for m in moves],
            'T': [m.get('T', 0.0) for m in moves]}


def _cycle_line(label: str, run: dict) -> str:
    picks = len(run['T']) / 2
    return (f'{label}: {run["time"]:.3f} s for {len(run["T"])} moves, '
            f'{picks / run["time"] * 60:.1f} picks per minute; outcomes '
            f'{sorted(set(run["outcomes"]))}')


def main() -> int:
    """Run the demo; return the exit status."""
    folder = os.path.join('demo_output', time.strftime('%Y%m%d-%H%M%S', time.gmtime()))
    os.makedirs(folder)
    bag = os.path.join(folder, 'bag')
    # The planner serves once the simulator and the recorder subscribe to its trajectory,
    # so that no plan is executed or recorded by nobody.
    arguments = {'planner_node': ['--ros-args', '-p', 'wait_for_subscribers:=2', '-p',
                                  f'dwell:={DWELL}'],
                 'simulator_node': []}
    processes = [subprocess.Popen([sys.executable, '-m', f'bspline_pnp.ros.{name}', *extra])
                 for name, extra in arguments.items()]
    recorder = subprocess.Popen([sys.executable, '-m', 'bspline_pnp.ros.recorder_node', '--out',
                                 bag])
    print(f'demo: started planner_node, simulator_node and recorder_node (pids '
          f'{", ".join(str(p.pid) for p in processes + [recorder])})', flush=True)
    rclpy.init()
    client = PlanClient()
    reports, states = [], []
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    client.node.create_subscription(DiagnosticArray, '/diagnostics',
                                    lambda m: reports.extend(m.status), qos)
    client.node.create_subscription(JointState, 'joint_states', states.append, qos)
    rows, cycles, status = [], [], 0
    try:
        if not client.spin_until(lambda: states and client.node.count_subscribers(
                'joint_trajectory') > 1 and client.node.count_subscribers('joint_states') > 1,
                time.monotonic() + 180.0):
            print('demo: the simulator did not come up', flush=True)
            return 1
        for label, start, goal in _moves():
            print(f'demo: planning {label} ...', flush=True)
            done = len(_simulated(reports))
            result = client.call(pose_message(start), pose_message(goal), timeout=30.0)
            simulated = {}
            if result['status'] == 'planned':
                print(f'demo:   T = {result["T"]:.4f} s; executing in simulation ...',
                      flush=True)
                client.spin_until(lambda: len(_simulated(reports)) > done,
                                  time.monotonic() + 30.0)
                new = _simulated(reports)[done:]
                simulated = {kv.key: kv.value for kv in new[0].values} if new else {}
                print(f'demo:   {new[0].message if new else "no report from the simulator"}',
                      flush=True)
            rows.append((label, result, simulated))
            if result['status'] != 'planned' or 'residual_u' not in simulated:
                status = 1
        print(f'demo: a pick-and-place cycle of {len(CYCLE)} moves (dwell {DWELL:g} s), '
              'one at a time, then back to back ...', flush=True)
        for label, back_to_back in (('one at a time', False), ('back to back', True)):
            run = run_cycle(client, CYCLE, back_to_back)
            cycles.append((label, run))
            print(f'demo:   {_cycle_line(label, run)}', flush=True)
            if set(run['outcomes']) != {'executed'}:
                status = 1
    finally:
        client.destroy()
        rclpy.try_shutdown()
        # All at once, as ros2 launch stops a cell: the recorder writes what has arrived
        # and closes the bag.
        for process in processes + [recorder]:
            process.send_signal(2)
        for process in processes + [recorder]:
            process.wait(timeout=20)
    _print_table(rows)
    if len(cycles) == 2:
        planned = sum(cycles[1][1]['T']) + DWELL * (len(CYCLE) - 1)
        print(f'\n{len(CYCLE)}-move cycle: planned {planned:.3f} s (the T of the moves and '
              f'the dwells); back to back {cycles[1][1]["time"]:.3f} s, one at a time '
              f'{cycles[0][1]["time"]:.3f} s ({cycles[0][1]["time"] / cycles[1][1]["time"]:.2f}'
              'x), from the first request to the last outcome')
    from bspline_pnp.tools import figures
    print('\ndemo: drawing the figures ...', flush=True)
    paths = figures.bag_figures(bag, os.path.join(folder, 'figures'))
    paths += figures.trajectory_figures(os.path.join(folder, 'figures'))
    print(f'demo: bag in {bag}, {len(paths)} figures in {os.path.join(folder, "figures")}')
    if recorder.returncode != 0 or not os.path.isfile(os.path.join(bag, 'metadata.yaml')):
        status = 1
    return status or modes_loop(folder)


#: The demo plant's modes: not the robot file's 20 Hz / 30 Hz (zeta 0.03).
PLANT = {'frequency_u': 16.5, 'damping_u': 0.02, 'frequency_v': 37.0, 'damping_v': 0.05}
NOISE = 0.5  # accelerometer noise, rms per component [m/s^2]


def modes_loop(folder: str) -> int:
    """Plan, record, identify, re-plan shaped, verify: the robot's modes from a recording.

    The EAC is planned unshaped and run on a simulated plant whose modes differ from the
    robot file's; the run is recorded as a bag with accelerometer noise; the modes are
    identified from the bag and written into a copy of the robot file; the EAC is
    re-planned shaped (ZVD) for them and run on the same plant. Returns 1 if a step
    failed.
    """
    from bspline_pnp.simulation.settings import build_config, load_values
    from bspline_pnp.simulation.vibration import simulate_move
    from bspline_pnp.tools.identify import identify, write_robot
    from bspline_pnp.tools.offline_bag import write_run
    print("\ndemo: the robot's modes from a recording (plan, record, identify, re-plan "
          'shaped, verify), offline', flush=True)
    values = dict(load_values(), **PLANT)
    plant = build_config(values, 'demo plant')
    believed = {m.axis: m for m in plant.robot.modes}
    print(f'demo:   robot file: horizontal {believed["horizontal"].frequency:g} Hz, vertical '
          f'{believed["vertical"].frequency:g} Hz; plant: {PLANT["frequency_u"]:g} Hz '
          f'(zeta {PLANT["damping_u"]:g}), {PLANT["frequency_v"]:g} Hz '
          f'(zeta {PLANT["damping_v"]:g})', flush=True)
    plan, record, before = simulate_move(plant)
    bag = os.path.join(folder, 'bag_modes')
    write_run(bag, plant.robot, plan, record, before, NOISE)
    print(f'demo:   unshaped EAC recorded to {bag} (accelerometer noise {NOISE:g} m/s^2 rms)',
          flush=True)
    identified = identify(bag)
    robot_file = write_robot('delta', identified['modes'],
                             os.path.join(folder, 'robot_identified.yaml'))
    for mode in identified['modes']:
        suffix = 'u' if mode['axis'] == 'horizontal' else 'v'
        truth, zeta = PLANT[f'frequency_{suffix}'], PLANT[f'damping_{suffix}']
        print(f'demo:   identified {mode["axis"]}: {mode["frequency"]:.3f} Hz '
              f'({mode["frequency"] / truth - 1:+.2%}), zeta {mode["damping"]:.4f} '
              f'({mode["damping"] / zeta - 1:+.1%}); R^2 {mode["fit_quality"]["r2"]:.4f}',
              flush=True)
    shaped_config = build_config(dict(values, robot=robot_file), 'demo plant')
    _, shaped_record, after = simulate_move(shaped_config, shaping='zvd')
    print(f'demo:   re-planned with shaping zvd for them ({robot_file})\n', flush=True)
    print(f'{"":>28}{"T [s]":>8}{"res_u":>9}{"res_v":>9}{"settle [s]":>12}')
    runs = (('unshaped, on the plant', before), ('shaped for the identified', after))
    for label, data in runs:
        settle = data['settle_time']
        print(f'{label:>28}{data["T"]:8.4f}{data["residual_u"]:9.3f}{data["residual_v"]:9.3f}'
              + (f'{settle:12.3f}' if settle is not None else f'{"-":>12}'))
    ratios = (after['residual_u'] / before['residual_u'],
              after['residual_v'] / before['residual_v'])
    print(f'\ndemo:   residual after / before: u {ratios[0]:.1%}, v {ratios[1]:.1%} '
          f'(target: at most 5 % on both axes: {"met" if max(ratios) <= 0.05 else "missed"})')
    path = _loop_figure(folder, record, shaped_record)
    print(f'demo:   figure {path}', flush=True)
    return 0


def _loop_figure(folder: str, before, after) -> str:
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    figures_folder = os.path.join(folder, 'figures')
    os.makedirs(figures_folder, exist_ok=True)
    figure, axes = pyplot.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for record, label in ((before, 'unshaped'), (after, 'shaped for the identified modes')):
        for axis in range(2):
            axes[axis].plot(record.t, record.end_effector[:, axis], lw=0.8, label=label)
    for axis, name in enumerate(('u (horizontal)', 'v (vertical)')):
        axes[axis].set_ylabel(f'{name} [m/s^2]')
        axes[axis].grid(True, alpha=0.3)
    axes[1].set_xlabel('time from the start of the move [s]')
    axes[0].legend()
    figure.suptitle('End-effector acceleration on the demo plant, before and after')
    figure.tight_layout()
    path = os.path.join(figures_folder, 'modes_loop.png')
    figure.savefig(path, dpi=100)
    pyplot.close(figure)
    return path


def _print_table(rows) -> None:
    print()
    print(f'{"move":>30} {"T [s]":>7} {"binding limit":>14} {"lambda":>7} {"k1":>6} {"k2":>6} '
          f'{"a_peak":>7} {"j_peak":>8} {"tau_max":>7} {"track":>8} {"res_u":>7} {"res_v":>7}')
    for label, result, simulated in rows:
        if result['status'] != 'planned':
            print(f'{label:>30}  {result["status"]}: {result.get("reason", "")}')
            continue
        torque = max(v for k, v in result.items() if k.startswith('peak_torque.'))
        track = float(simulated.get('tracking_error_max', 'nan'))
        print(f'{label:>30} {result["T"]:7.4f} {result["binding_limit"]:>14} '
              f'{result["lambda"]:7.3g} {result["k1"]:6.3f} {result["k2"]:6.3f} '
              f'{result["peak_acceleration"]:7.1f} {result["peak_jerk"]:8.0f} {torque:7.1f} '
              f'{track:8.2e} {float(simulated.get("residual_u", "nan")):7.2f} '
              f'{float(simulated.get("residual_v", "nan")):7.2f}')
    print('\na_peak [m/s^2], j_peak [m/s^3]: planned Cartesian peaks; tau_max [N m]: planned '
          'peak joint torque;\ntrack [rad]: simulated peak tracking error; res_u, res_v '
          '[m/s^2]: simulated residual vibration')


if __name__ == '__main__':
    sys.exit(main())
