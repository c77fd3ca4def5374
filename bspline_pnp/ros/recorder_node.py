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

"""The recorder node: raw subscriptions to the configured topics, written to a rosbag2 bag.

Subscribes with ``raw=True`` (the exact CDR bytes, as rosbag2 records them) to each
configured topic as soon as it appears in the graph (checked twice a second, so topics
that appear late are picked up), with reliable, volatile QoS, and writes every message
with its receipt time to an MCAP bag (``bag.BagWriter``). SIGINT and SIGTERM close the
bag cleanly (last chunk, summary, metadata.yaml with the message counts).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from typing import Optional, Sequence

from bspline_pnp.ros.bag import BagWriter
from bspline_pnp.ros.conversions import status_report
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

#: Relative names resolve in the recorder's namespace (``/cell1/joint_trajectory``).
DEFAULT_TOPICS = ('joint_trajectory', 'joint_states', 'planned_path', '/diagnostics',
                  'end_effector_acceleration')
DISCOVERY_PERIOD = 0.5
STATUS_PERIOD = 1.0


def namespaced(topics: Sequence[str], namespace: str) -> list:
    """Absolute topic names: relative ones resolved in ``namespace`` ('' or '/a/b')."""
    prefix = namespace.rstrip('/')
    return [t if t.startswith('/') else f'{prefix}/{t}' for t in topics]


class RecorderNode(Node):
    """Records the configured topics into one bag until shutdown."""

    def __init__(self, out: str, topics: Sequence[str] = DEFAULT_TOPICS,
                 chunk_period: float = 0.5):
        """Open the bag and start watching the graph for the topics."""
        super().__init__('recorder_node')
        self.bag = BagWriter(out, chunk_period)
        self._wanted = namespaced(topics, self.get_namespace())
        self._recording = {}
        self._qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self._discover()
        self.create_timer(DISCOVERY_PERIOD, self._discover)
        self._out = out
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(STATUS_PERIOD, self._report_status)
        self.get_logger().info(f'recording {self._wanted} to {out}')

    def _report_status(self) -> None:
        missing = [t for t in self._wanted if t not in self._recording]
        counts = self.bag.counts
        values = [('bag', self._out), ('messages', str(sum(counts.values())))]
        values += [(f'messages.{t}', str(counts.get(t, 0))) for t in self._wanted]
        message = f'recording {len(self._recording)} of {len(self._wanted)} topics'
        if missing:
            message += f'; waiting for {", ".join(missing)}'
        self._diagnostics.publish(status_report(
            self.get_fully_qualified_name(), DiagnosticStatus.OK, message, 'recorder',
            time.time_ns(), values))

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic not in self._wanted or topic in self._recording or not types:
                continue
            msgtype = types[0]
            module, _, name = msgtype.rpartition('/')
            package = module.split('/')[0]
            message_class = getattr(__import__(f'{package}.msg', fromlist=[name]), name)
            self.bag.add_topic(topic, msgtype)
            self._recording[topic] = self.create_subscription(
                message_class, topic, lambda data, topic=topic: self._on_message(topic, data),
                self._qos, raw=True)
            self.get_logger().info(f'recording {topic} ({msgtype})')

    def _on_message(self, topic: str, data: bytes) -> None:
        self.bag.write(topic, time.time_ns(), data)


def record(out: str, topics: Sequence[str] = DEFAULT_TOPICS, args: Optional[list] = None,
           chunk_period: float = 0.5) -> dict:
    """Record until SIGINT or SIGTERM; return the message counts per topic."""
    rclpy.init(args=args)
    node = None
    try:
        node = RecorderNode(out, topics, chunk_period)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():  # a signal shut the context down under the executor: that is a stop
            raise
    finally:
        for stop in (signal.SIGINT, signal.SIGTERM):  # a second signal must not cut the close
            signal.signal(stop, signal.SIG_IGN)
        counts = {}
        if node is not None:
            node.bag.close()
            counts = dict(node.bag.counts)
            node.destroy_node()
        rclpy.try_shutdown()
    return counts


def main(argv: Optional[list] = None) -> int:
    """Entry point of ``recorder_node --out DIR [--topics T ...]``."""
    parser = argparse.ArgumentParser(prog='recorder_node', description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True, help='bag folder to create')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS))
    args, ros_args = parser.parse_known_args(argv)
    counts = record(args.out, args.topics, ros_args)
    print(f'recorder_node: wrote {sum(counts.values())} messages to {args.out}: {counts}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
