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

"""The recorder over DDS: every message in the bag, two independent readers, kills."""

import pathlib
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from mcap.reader import make_reader, NonSeekingReader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Path
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_helpers import bag_messages, read_output, start_node, stop_node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
import yaml

pytestmark = pytest.mark.ros

TOPICS = {'/joint_trajectory': JointTrajectory, '/joint_states': JointState,
          '/planned_path': Path, '/diagnostics': DiagnosticArray,
          '/end_effector_acceleration': AccelStamped}


def _spin(node, seconds, done=lambda: False):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not done():
        rclpy.spin_once(node, timeout_sec=0.02)
    return done()


def _simulator_config(tmp_path):
    path = tmp_path / 'simulator.yaml'
    path.write_text('simulator_node:\n  ros__parameters:\n    residual_window: 0.3\n')
    return str(path)


@pytest.mark.parametrize('stop', ['recorder_last', 'all_at_once'])
def test_every_message_of_a_run_is_in_the_bag(tmp_path, stop):
    # all_at_once: as ros2 launch and bring-up stop a cell; recorder_last: by hand.
    bag = tmp_path / 'bag'
    recorder = _start_recorder(bag)
    nodes = [start_node('bspline_pnp.ros.planner_node'),
             start_node('bspline_pnp.ros.simulator_node', '-p',
                        f'config_file:={_simulator_config(tmp_path)}')]
    rclpy.init()
    node = rclpy.create_node('recorder_test')
    received = {topic: [] for topic in TOPICS}
    statuses = []
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for topic, kind in TOPICS.items():
        node.create_subscription(kind, topic, lambda d, t=topic: received[t].append(
            (time.monotonic(), bytes(d))), qos, raw=True)
    planner = []
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: (statuses.extend(
        s for s in m.status if s.name == '/recorder_node: status'), planner.extend(
        s for s in m.status if s.name == '/planner_node: status')), qos)
    # Publishers the recorder must be matched with before the window opens: one per topic,
    # and on /diagnostics the planner's, the simulator's and its own.
    expected = {topic: 3 if topic == '/diagnostics' else 1 for topic in TOPICS}

    def recorder_matched():
        for status in statuses:
            values = {kv.key: kv.value for kv in status.values}
            if all(int(values.get(f'publishers.{t}', 0)) >= n for t, n in expected.items()):
                return True
        return False

    def simulator_matched():  # the trajectory reaches the recorder, this test and the simulator
        return any(int({kv.key: kv.value for kv in s.values}.get('trajectory_subscribers', 0))
                   >= 3 for s in planner)
    try:
        # The recorder's own status says when it is matched with every publisher: from
        # then on it loses nothing they publish. The planner's says when its trajectory
        # publisher is matched with the simulator too (a volatile topic: a plan sent
        # before would not be executed).
        assert _spin(node, 180, recorder_matched), [
            {kv.key: kv.value for kv in s.values} for s in statuses[-1:]]
        assert _spin(node, 60, simulator_matched), [
            {kv.key: kv.value for kv in s.values} for s in planner[-1:]]
        # And this test must hear the simulator's /diagnostics before its move report
        # (volatile): once found to be matched only after that report had gone out.
        assert _spin(node, 60, lambda: any(b'/simulator_node: status' in data
                                           for _, data in received['/diagnostics']))
        began = time.monotonic()
        from bspline_pnp.ros.client import pose_message
        from bspline_pnp.robots.config import load_robot
        from nav_msgs.srv import GetPlan
        robot = load_robot('delta')
        home, _ = robot.forward_kinematics(robot.home[None])
        client = node.create_client(GetPlan, 'plan_pick_place')
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(GetPlan.Request(start=pose_message(tuple(home[0])),
                                                   goal=pose_message((-0.35, 0.0, -0.8))))
        assert _spin(node, 20, future.done) and len(future.result().plan.poses) == 5
        # (a bound, not a wait: it ends at the report; on failure it says what happened)
        assert _spin(node, 60, lambda: any(
            b'move done' in data for _, data in received['/diagnostics'])), [
            (s.name, s.message, {kv.key: kv.value for kv in s.values})
            for _, d in received['/diagnostics']
            for s in deserialize_message(d, DiagnosticArray).status
            if 'status' not in s.name or 'simulator' in s.name][-12:] + [
            {t: len(m) for t, m in received.items()}] + [
            read_output(p)[1][-3000:] for p in nodes]
        # The window compared ends at the move report. The barrier before the stop: a
        # recorder status published after that report, so the recorder has taken in what
        # was published before it (the stop itself waits for no publisher, as rosbag2's).
        cut = time.monotonic()
        seen = len(statuses)
        assert _spin(node, 30, lambda: len(statuses) > seen)
        if stop == 'all_at_once':
            for process in nodes + [recorder]:
                process.send_signal(signal.SIGINT)
        for process in nodes:
            code, _, err = stop_node(process)
            assert code == 0 and 'Traceback' not in err, err
        recorder.send_signal(signal.SIGINT)
        code, out, err = stop_node(recorder, timeout=30)
        assert code == 0, err
        assert 'lost before they reached the recorder: 0' in out, out
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for process in nodes + [recorder]:
            stop_node(process)
    in_bag = bag_messages(bag)
    for topic in TOPICS:  # every message seen while both were listening is in the bag
        window = [data for t, data in received[topic] if began <= t <= cut]
        assert window, topic
        # Compared as messages: the CDR padding bytes are not defined (two serializations
        # of one message may differ there), the fields are.
        kind = TOPICS[topic]
        recorded = [deserialize_message(d, kind) for d in in_bag.get(topic, [])]
        missing = [d for d in window if deserialize_message(d, kind) not in recorded]
        assert not missing, (topic, len(missing), len(window))
    assert len(in_bag['/joint_trajectory']) == 1 and len(in_bag['/planned_path']) == 1
    assert len(in_bag['/joint_states']) > 20
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in metadata['topics_with_message_count']}
    assert counts == {topic: len(messages) for topic, messages in in_bag.items()}
    assert metadata['message_count'] == sum(counts.values())
    assert metadata['storage_identifier'] == 'mcap'
    mcap_file = next(bag.glob('*.mcap'))
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = {}
        for _, channel, message, ros in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append((message.data, ros))
    assert {t: len(m) for t, m in decoded.items()} == counts
    assert all(data in set(in_bag[t]) for t, items in decoded.items() for data, _ in items)
    trajectory = decoded['/joint_trajectory'][0][1]
    assert list(trajectory.joint_names) == list(robot.joint_names)
    assert 'recorder_node: wrote' in out
    from bspline_pnp.tools.figures import bag_figures
    paths = bag_figures(str(bag), str(tmp_path / 'figures'))
    assert sorted(pathlib.Path(p).name for p in paths) == [
        'fig05_bag_acceleration_jerk.png', 'fig09_bag_joint_acceleration.png',
        'fig10_bag_joint_jerk.png', 'fig12_joint_torque.png',
        'fig13_end_effector_acceleration.png']
    assert all(pathlib.Path(p).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' for p in paths)


def _start_recorder(bag, *extra):
    import sys
    from ros_helpers import start_process
    return start_process([sys.executable, '-m', 'bspline_pnp.ros.recorder_node', '--out', str(bag),
                          *extra])


def _count_readable(mcap_file: pathlib.Path):
    """Messages readable from the start of a (possibly cut) MCAP file, and whether it ended."""
    count = 0
    with open(mcap_file, 'rb') as stream:
        try:
            for _ in NonSeekingReader(stream).iter_messages(log_time_order=False):
                count += 1
        except Exception:  # noqa: B902 - any decoding error marks the cut
            return count, False
    return count, True


@pytest.mark.parametrize('kill', [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_recording_stays_readable(tmp_path, kill):
    bag = tmp_path / 'bag'
    simulator = start_node('bspline_pnp.ros.simulator_node', '-p',
                           f'config_file:={_simulator_config(tmp_path)}')
    recorder = _start_recorder(bag, '--topics', '/joint_states')
    try:
        deadline = time.monotonic() + 180
        mcap_file = None
        while time.monotonic() < deadline:
            files = list(bag.glob('*.mcap')) if bag.exists() else []
            if files and _count_readable(files[0])[0] >= 100:
                mcap_file = files[0]
                break
            time.sleep(0.2)
        assert mcap_file is not None, 'the recording did not start'
        recorder.send_signal(kill)
        code, _, err = stop_node(recorder, timeout=30)
    finally:
        stop_node(simulator)
        stop_node(recorder)
    count, complete = _count_readable(mcap_file)
    assert count >= 100
    if kill == signal.SIGKILL:
        assert code == -signal.SIGKILL and not (bag / 'metadata.yaml').exists()
    else:
        assert code == 0, err
        assert complete
        assert count == sum(len(m) for m in bag_messages(bag).values())


def test_what_arrived_before_the_stop_is_taken_by_the_drain():
    # A stop used to close the bag at once: messages the middleware had received (and
    # acknowledged) but the recorder had not taken yet were lost. The drain takes them all.
    from bspline_pnp.ros.recorder_node import drain
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    rclpy.init()
    try:
        reader, writer = rclpy.create_node('drain_reader'), rclpy.create_node('drain_writer')
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        taken = []
        reader.create_subscription(String, 'drain_test', taken.append, qos, raw=True)
        publisher = writer.create_publisher(String, 'drain_test', qos)
        executor = SingleThreadedExecutor()
        executor.add_node(reader)
        assert _spin(reader, 30, lambda: publisher.get_subscription_count() == 1)
        for k in range(60):
            publisher.publish(String(data=str(k)))
        # Acknowledged: every message is in the reader's queue; none has been taken yet.
        assert publisher.wait_for_all_acked(Duration(seconds=10))
        assert taken == []
        assert drain(executor, 10.0)
        assert [deserialize_message(d, String).data for d in taken] == \
            [str(k) for k in range(60)]
        executor.shutdown()
        reader.destroy_node()
        writer.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize('how', ['record --namespace', 'recorder_node remapped'])
def test_the_recorder_follows_the_cells_namespace_and_remaps(tmp_path, how):
    # Issue 24: `record --topics joint_trajectory --namespace /cell1` recorded
    # /joint_trajectory (0 messages), and the launch file's recorder did not follow
    # trajectory_topic (it remaps joint_trajectory as the planner does).
    import sys
    from ros_helpers import start_process
    bag = tmp_path / 'bag'
    if how == 'record --namespace':
        topic = '/cell1/joint_trajectory'
        recorder = start_process([sys.executable, '-m', 'bspline_pnp.tools.cli', 'record',
                                  '--out', str(bag), '--topics', 'joint_trajectory',
                                  '--namespace', '/cell1'])
    else:
        topic = '/cell1/controller/joint_trajectory'
        recorder = _start_recorder(bag, '--topics', 'joint_trajectory', '--ros-args', '-r',
                                   '__ns:=/cell1', '-r', 'joint_trajectory:=controller/'
                                   'joint_trajectory')
    rclpy.init()
    node = rclpy.create_node('recorder_namespace_test')
    try:
        publisher = node.create_publisher(JointTrajectory, topic, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE))
        assert _spin(node, 60, lambda: publisher.get_subscription_count() > 0), read_output(
            recorder)
        publisher.publish(JointTrajectory(joint_names=['a']))
        _spin(node, 0.5)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        code, out, err = stop_node(recorder, timeout=30)
    assert code == 0, out + err
    assert {t: len(m) for t, m in bag_messages(bag).items()} == {topic: 1}
