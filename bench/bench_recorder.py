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

"""Benchmark: recording throughput of joint_states at 1 kHz, with CPU use.

A publisher process sends sensor_msgs/JointState at 1 kHz (ten per 10 ms tick) for a
fixed time while the recorder node writes them to an MCAP bag. Prints the published and
recorded counts, messages/s, MB/s and the CPU time of each process over the run.
Run it in a private network namespace (``make bench`` does). Asserts nothing.
"""

import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import yaml

SECONDS = 10.0
PUBLISHER = """
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('bench_joint_states')
pub = node.create_publisher(JointState, 'joint_states',
                            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
while pub.get_subscription_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(1.0)
sent, start = 0, time.monotonic()
names = ['arm_1', 'arm_2', 'arm_3', 'tool_rotation']
while time.monotonic() - start < float(sys.argv[1]):
    for _ in range(10):
        message = JointState(name=names, position=[0.1] * 4, velocity=[0.2] * 4,
                             effort=[0.3] * 4)
        message.header.stamp = node.get_clock().now().to_msg()
        pub.publish(message)
        sent += 1
    target = start + sent / 1000.0
    time.sleep(max(0.0, target - time.monotonic()))
print(sent, flush=True)
time.sleep(1.0)
"""


def _cpu(pid):
    with open(f'/proc/{pid}/stat', encoding='ascii') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main():
    """Run the benchmark and print the figures."""
    folder = pathlib.Path(tempfile.mkdtemp(prefix='bspline_pnp_bench_'))
    bag = folder / 'bag'
    recorder = subprocess.Popen([sys.executable, '-m', 'bspline_pnp.ros.recorder_node', '--out',
                                 str(bag), '--topics', '/joint_states'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    publisher = subprocess.Popen([sys.executable, '-c', PUBLISHER, str(SECONDS)],
                                 stdout=subprocess.PIPE, text=True)
    time.sleep(0.5)
    cpu_recorder0, cpu_publisher0 = _cpu(recorder.pid), _cpu(publisher.pid)
    sent = int(publisher.stdout.readline())
    cpu_recorder, cpu_publisher = _cpu(recorder.pid), _cpu(publisher.pid)
    publisher.wait(timeout=30)
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=30)
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    recorded = metadata['message_count']
    duration = metadata['duration']['nanoseconds'] * 1e-9
    size = sum(p.stat().st_size for p in bag.glob('*.mcap'))
    print(f'joint_states at 1 kHz for {SECONDS:g} s into an MCAP bag')
    print(f'  published {sent}, recorded {recorded} ({recorded / sent:.1%})')
    print(f'  {recorded / duration:.0f} messages/s, {size / duration / 1e6:.3f} MB/s '
          f'({size / recorded:.0f} bytes per message in the file)')
    print(f'  CPU over the run: recorder {cpu_recorder - cpu_recorder0:.2f} s '
          f'({(cpu_recorder - cpu_recorder0) / SECONDS:.0%} of one core), publisher '
          f'{cpu_publisher - cpu_publisher0:.2f} s '
          f'({(cpu_publisher - cpu_publisher0) / SECONDS:.0%})')


if __name__ == '__main__':
    main()
