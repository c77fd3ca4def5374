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

"""The robot's modes from a recording: offline bags, identification, the loop."""

import json

from bspline_pnp.robots.config import load_robot
from bspline_pnp.ros.bag import BagWriter
from bspline_pnp.simulation.settings import build_config, load_values
from bspline_pnp.simulation.vibration import simulate_move
from bspline_pnp.tools.identify import IdentificationError, identify, write_robot
from bspline_pnp.tools.offline_bag import write_run
from geometry_msgs.msg import AccelStamped
from helpers import run_cli
from mcap.reader import make_reader
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu

#: Plant modes drawn at random (seeded) in the ranges the product promises: 12-60 Hz,
#: damping 0.01-0.08, on both axes.
DRAWS = [tuple(v) for v in np.random.default_rng(2027).uniform(
    [12.0, 12.0, 0.01, 0.01], [60.0, 60.0, 0.08, 0.08], (6, 4))]


def _plant(frequency_u, frequency_v, damping_u, damping_v, **extra):
    values = dict(load_values(), frequency_u=frequency_u, frequency_v=frequency_v,
                  damping_u=damping_u, damping_v=damping_v, **extra)
    return build_config(values, 'test plant'), values


def _run(tmp_path, draw, noise, seed=0, name='bag'):
    config, _ = _plant(*draw)
    plan, record, summary = simulate_move(config)
    bag = tmp_path / name
    write_run(str(bag), config.robot, plan, record, summary, noise, seed)
    return str(bag), summary


@pytest.mark.parametrize('noise, frequency_tolerance, damping_tolerance',
                         [(0.0, 0.01, 0.20), (0.5, 0.02, 0.30)])
@pytest.mark.parametrize('draw', DRAWS, ids=[f'{a:.0f}Hz-{b:.0f}Hz' for a, b, _, _ in DRAWS])
def test_one_moves_bag_gives_both_modes(tmp_path, draw, noise, frequency_tolerance,
                                        damping_tolerance):
    bag, _ = _run(tmp_path, draw, noise, seed=int(draw[0] * 100))
    result = identify(bag)
    modes = {m['axis']: m for m in result['modes']}
    frequency_u, frequency_v, damping_u, damping_v = draw
    for axis, frequency, damping in (('horizontal', frequency_u, damping_u),
                                     ('vertical', frequency_v, damping_v)):
        mode = modes[axis]
        assert mode['frequency'] == pytest.approx(frequency, rel=frequency_tolerance), axis
        assert mode['damping'] == pytest.approx(damping, rel=damping_tolerance), axis
        assert mode['fit_quality']['r2'] > 0.8 and mode['fit_quality']['snr'] > 8.0
    assert result['topic'] == '/end_effector_acceleration' and result['moves'] == 1


def test_the_offline_bag_has_the_nodes_topics_and_reads_with_mcap(tmp_path):
    bag, summary = _run(tmp_path, DRAWS[0], 0.0)
    with open(next(iter(sorted((tmp_path / 'bag').glob('*.mcap')))), 'rb') as stream:
        channels = {c.topic: c.message_encoding for c in
                    make_reader(stream).get_summary().channels.values()}
    assert set(channels) == {'/joint_trajectory', '/joint_states',
                             '/end_effector_acceleration', '/diagnostics'}
    assert set(channels.values()) == {'cdr'}
    run = run_cli('plot', bag, '--out', str(tmp_path / 'figures'), '--json')
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)['figures']
    assert summary['saturated_steps'] == 0


def test_imu_messages_work_too_and_the_axis_is_the_moves_direction(tmp_path):
    # A move along y (not x): the horizontal axis is found from the acceleration.
    config, _ = _plant(25.0, 40.0, 0.02, 0.04)
    plan, record, summary = simulate_move(config, start=(0.0, -0.3, -0.8, 0.0),
                                          goal=(0.0, 0.3, -0.8, 0.0), height=0.03)
    bag = tmp_path / 'imu'
    from bspline_pnp.tools.offline_bag import end_effector_acceleration, START_NS
    writer = BagWriter(str(bag))
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu')
    acceleration = end_effector_acceleration(record)
    for t, a in zip(record.t, acceleration):
        message = Imu()
        stamp = START_NS + int(round(t * 1e9))
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp, 10 ** 9)
        (message.linear_acceleration.x, message.linear_acceleration.y,
         message.linear_acceleration.z) = (float(v) for v in a)
        writer.write('/imu', stamp, serialize_message(message))
    writer.close()
    result = identify(str(bag), '/imu')  # no trajectory: the move is found in the signal
    modes = {m['axis']: m for m in result['modes']}
    assert modes['horizontal']['frequency'] == pytest.approx(25.0, rel=0.01)
    assert modes['vertical']['frequency'] == pytest.approx(40.0, rel=0.01)


def test_a_bag_without_a_move_or_vibration_is_refused(tmp_path):
    still = tmp_path / 'still'
    writer = BagWriter(str(still))
    writer.add_topic('/end_effector_acceleration', 'geometry_msgs/msg/AccelStamped')
    rng = np.random.default_rng(1)
    for k in range(2000):
        message = AccelStamped()
        message.header.stamp.sec, message.header.stamp.nanosec = 1, k * 1_000_000
        message.accel.linear.z = float(rng.normal(scale=0.5))
        writer.write('/end_effector_acceleration', 10 ** 9 + k * 10 ** 6,
                     serialize_message(message))
    writer.close()
    with pytest.raises(IdentificationError, match='no move found'):
        identify(str(still))
    empty = tmp_path / 'empty'
    writer = BagWriter(str(empty))
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    writer.close()
    with pytest.raises(IdentificationError, match='no acceleration topic'):
        identify(str(empty))
    # a shaped move leaves too little ringing to fit: refused, not guessed
    config, _ = _plant(20.0, 30.0, 0.03, 0.03)
    plan, record, summary = simulate_move(config, shaping='zvd')
    write_run(str(tmp_path / 'quiet'), config.robot, plan, record, summary, 2.0)
    with pytest.raises(IdentificationError, match='too little residual vibration'):
        identify(str(tmp_path / 'quiet'))


def test_identify_cli_writes_a_robot_file_with_the_modes(tmp_path):
    bag, _ = _run(tmp_path, DRAWS[1], 0.5)
    out = tmp_path / 'robot.yaml'
    run = run_cli('identify', bag, '--json', '--write-robot', str(out))
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    robot = load_robot(str(out))
    by_axis = {m.axis: m for m in robot.modes}
    for mode in data['modes']:
        assert by_axis[mode['axis']].frequency == pytest.approx(mode['frequency'], rel=1e-5)
    assert robot.name == load_robot('delta').name
    # as the README shows it, without --json: the table of the modes (it crashed on
    # every successful fit: TypeError in the printer)
    text = run_cli('identify', bag)
    assert text.returncode == 0, text.stderr
    assert 'horizontal' in text.stdout and 'vertical' in text.stdout and 'R^2' in text.stdout
    refused = run_cli('identify', str(tmp_path / 'missing'), '--json')
    assert refused.returncode == 2 and json.loads(refused.stdout)['status'] == 'invalid'
    with pytest.raises(Exception):
        write_robot('delta', [{'axis': 'sideways', 'frequency': 1.0, 'damping': 0.1}],
                    str(tmp_path / 'bad.yaml'))


LOOP = [(16.5, 37.0, 0.02, 0.05)] + DRAWS  # the demo's plant, then the random ones


@pytest.mark.parametrize('draw', LOOP, ids=[f'{a:.0f}Hz-{b:.0f}Hz' for a, b, _, _ in LOOP])
def test_the_loop_identifies_and_the_shaped_replan_arrives_settled(tmp_path, draw):
    # Plan unshaped on a plant whose modes differ from the robot file's, record,
    # identify, re-plan shaped for the identified modes, verify on the same plant.
    config, values = _plant(*draw)
    plan, record, before = simulate_move(config)
    write_run(str(tmp_path / 'bag'), config.robot, plan, record, before, 0.5)
    modes = identify(str(tmp_path / 'bag'))['modes']
    robot_file = write_robot('delta', modes, str(tmp_path / 'robot.yaml'))
    shaped, _ = _plant(*draw, robot=robot_file)
    _, _, after = simulate_move(shaped, shaping='zvd')
    ratios = (after['residual_u'] / before['residual_u'],
              after['residual_v'] / before['residual_v'])
    print(f'residual after / before: u {ratios[0]:.2%}, v {ratios[1]:.2%}')
    assert max(ratios) <= 0.05
    assert after['saturated_steps'] == 0
    # the shaped run settles within its window, sooner than the unshaped one (which on
    # lightly damped plants does not settle within its 2 s at all)
    assert after['settle_time'] is not None
    assert before['settle_time'] is None or after['settle_time'] < before['settle_time']


def _renamed_copy(source, target, rename):
    """Write a bag with the messages of ``source``, each topic renamed by ``rename``."""
    from bspline_pnp.ros.bag import read_messages
    contents = read_messages(str(source))
    writer = BagWriter(str(target))
    for topic, msgtype in contents.topics.items():
        writer.add_topic(rename(topic), msgtype)
    for topic, _, stamp, data in contents.messages:
        writer.write(rename(topic), stamp, data)
    writer.close()


def test_a_namespaced_or_remapped_bag_gives_the_same_figures(tmp_path):
    # Issue 24: plot on a /cell2 bag printed `figures: []` and exited 0; with a remapped
    # trajectory topic it dropped Figs. 9-10.
    bag, _ = _run(tmp_path, DRAWS[0], 0.0)

    def figures(path, out):
        run = run_cli('plot', str(path), '--out', str(tmp_path / out), '--json')
        assert run.returncode == 0, run.stderr
        return sorted(p.rsplit('/', 1)[-1] for p in json.loads(run.stdout)['figures'])
    plain = figures(bag, 'plain')
    assert 'fig09_bag_joint_acceleration.png' in plain and len(plain) >= 4, plain
    _renamed_copy(bag, tmp_path / 'cell2', lambda t: '/cell2' + t)
    assert figures(tmp_path / 'cell2', 'cell2') == plain
    _renamed_copy(bag, tmp_path / 'remapped', lambda t: t.replace(
        '/joint_trajectory', '/cell1/joint_trajectory_controller/joint_trajectory'))
    assert figures(tmp_path / 'remapped', 'remapped') == plain
    assert identify(str(tmp_path / 'cell2'))['topic'] == '/cell2/end_effector_acceleration'


def test_plot_refuses_a_bag_with_nothing_it_can_draw(tmp_path):
    bag = tmp_path / 'other'
    writer = BagWriter(str(bag))
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu')
    writer.write('/imu', 10 ** 9, serialize_message(Imu()))
    writer.close()
    run = run_cli('plot', str(bag), '--out', str(tmp_path / 'figures'))
    assert run.returncode != 0 and "['/imu']" in run.stderr, run.stdout + run.stderr
    assert 'trajectory_msgs/msg/JointTrajectory' in run.stderr


def _rotation(axis, degrees):
    from scipy.spatial.transform import Rotation
    return Rotation.from_rotvec(np.radians(degrees) * np.asarray(axis, dtype=float))


#: Sensor frames (rotation of the base frame into the sensor's): as mounted, turned 30 deg
#: about the vertical, tilted 10 deg, upside down, and all of it at once.
FRAMES = {'aligned': _rotation((0, 0, 1), 0.0), 'turned': _rotation((0, 0, 1), 30.0),
          'tilted': _rotation((1, 0, 0), 10.0), 'upside_down': _rotation((1, 0, 0), 180.0),
          'turned_tilted_offset': _rotation((0, 1, 0), 10.0) * _rotation((0, 0, 1), 30.0)}


def _sensor_bag(path, record, frame, kind, offset=(0.0, 0.0, 0.0), gravity=9.80665,
                noise=0.0):
    """Write what a real sensor reports: gravity (specific force up), in its own frame."""
    from bspline_pnp.tools.offline_bag import end_effector_acceleration, START_NS
    reading = frame.inv().apply(end_effector_acceleration(record) + [0.0, 0.0, gravity])
    reading = reading + np.asarray(offset)
    reading = reading + np.random.default_rng(11).normal(scale=noise, size=reading.shape)
    writer = BagWriter(str(path))
    msgtype = {'accel': 'geometry_msgs/msg/AccelStamped', 'imu': 'sensor_msgs/msg/Imu'}[kind]
    writer.add_topic('/sensor', msgtype)
    for t, a in zip(record.t, reading):
        message = AccelStamped() if kind == 'accel' else Imu()
        linear = message.accel.linear if kind == 'accel' else message.linear_acceleration
        stamp = START_NS + int(round(t * 1e9))
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp, 10 ** 9)
        linear.x, linear.y, linear.z = (float(v) for v in a)
        writer.write('/sensor', stamp, serialize_message(message))
    writer.close()
    return str(path)


@pytest.mark.parametrize('frame', sorted(FRAMES))
def test_the_accelerometer_alone_with_gravity_in_any_frame_gives_the_modes(tmp_path, frame):
    # Issue 24: with gravity in the signal and no trajectory topic, a 20 Hz, zeta 0.03
    # horizontal mode came out as 14.0 Hz, zeta 0.12, with R^2 given and no refusal.
    config, _ = _plant(20.0, 30.0, 0.03, 0.03)
    _, record, _ = simulate_move(config)
    # the last also with a constant offset and noise (0.5 m/s^2 rms, as a MEMS sensor)
    offset, noise = ((0.2, -0.15, 0.3), 0.5) if frame.endswith('offset') else ((0, 0, 0), 0)
    for kind in ('accel', 'imu'):
        bag = _sensor_bag(tmp_path / f'{frame}_{kind}', record, FRAMES[frame], kind, offset,
                          noise=noise)
        result = identify(bag)
        modes = {m['axis']: m for m in result['modes']}
        assert result['moves'] == 1
        for axis, frequency in (('horizontal', 20.0), ('vertical', 30.0)):
            assert modes[axis]['frequency'] == pytest.approx(frequency, rel=0.01 + 0.01 * (
                noise > 0)), (kind, modes)
            assert modes[axis]['damping'] == pytest.approx(0.03, rel=0.2 + 0.1 * (
                noise > 0)), (kind, modes)


def test_a_reading_at_rest_that_is_neither_gravity_nor_none_needs_the_vertical(tmp_path):
    config, _ = _plant(20.0, 30.0, 0.03, 0.03)
    _, record, _ = simulate_move(config)
    frame = FRAMES['tilted']
    bag = _sensor_bag(tmp_path / 'odd', record, frame, 'accel', gravity=4.0)
    with pytest.raises(IdentificationError, match='neither gravity .* give it'):
        identify(bag)
    up = frame.inv().apply([0.0, 0.0, 1.0])
    modes = {m['axis']: m for m in identify(bag, vertical=up)['modes']}
    assert modes['horizontal']['frequency'] == pytest.approx(20.0, rel=0.01)
    assert modes['vertical']['frequency'] == pytest.approx(30.0, rel=0.01)
    run = run_cli('identify', bag, '--vertical', *(f'{v:.9f}' for v in up), '--json')
    assert run.returncode == 0, run.stderr
    refused = run_cli('identify', bag, '--json')
    assert refused.returncode == 1 and 'neither gravity' in refused.stdout, refused.stdout
