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
configured topic, with reliable, volatile QoS, and writes every message with its receipt
time to an MCAP bag (``bag.BagWriter``). The package's own topics (``KNOWN_TYPES``, by
their last name segment) are subscribed at once, before any publisher exists, so that
nothing published after the planner has seen the recorder is lost; other topics as soon
as they appear in the graph (checked twice a second). SIGINT and SIGTERM stop it as
rosbag2's recorder stops: what has arrived is written, the bag is closed (last chunk,
summary, metadata.yaml with the message counts), and the messages the middleware reports
lost on the way (its message-lost events) are counted and said; a stop never waits for
the publishers.

A topic that cannot be recorded (a type the bag's type store does not know) is skipped
and named (WARN in the status, one log line); the others are recorded. Chunks are flushed
on a timer, every ``chunk_period``, also when no message comes, so a recorder killed
after a burst keeps the burst. The counts are of what has reached the disk.

A failure to write (a full disk, a file-size limit, a folder that goes away) stops the
recording, not the node: the bag is closed as far as the disk allows (every chunk
written before stays readable; chunks are flushed every ``chunk_period``), the error is
logged once, and the status report on ``/diagnostics`` turns ERROR with the reason and the
count of messages dropped since. The motion nodes never depend on the recorder.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import NamedTuple, Optional, Sequence

from bspline_pnp.ros.bag import BagWriter, CHUNK_PERIOD
from bspline_pnp.ros.conversions import message_class, status_report
from bspline_pnp.ros.node_parameters import run_node
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor, TimeoutException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

#: Relative names resolve in the recorder's namespace (``/cell1/joint_trajectory``).
DEFAULT_TOPICS = ('joint_trajectory', 'joint_states', 'planned_path', '/diagnostics',
                  'end_effector_acceleration')
#: Message types of the package's topics, by the last segment of the topic name.
KNOWN_TYPES = {'joint_trajectory': 'trajectory_msgs/msg/JointTrajectory',
               'joint_states': 'sensor_msgs/msg/JointState',
               'planned_path': 'nav_msgs/msg/Path',
               'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
               'end_effector_acceleration': 'geometry_msgs/msg/AccelStamped'}
DISCOVERY_PERIOD = 0.5
STATUS_PERIOD = 1.0
#: Longest the recorder goes on writing what has arrived after a stop signal [s].
DRAIN_DEADLINE = 1.0


def namespaced(topics: Sequence[str], namespace: str) -> list:
    """Absolute topic names: relative ones resolved in ``namespace`` ('' or '/a/b')."""
    prefix = namespace.rstrip('/')
    return [t if t.startswith('/') else f'{prefix}/{t}' for t in topics]


class RecorderNode(Node):
    """Records the configured topics into one bag until shutdown."""

    def __init__(self, out: str, topics: Sequence[str] = DEFAULT_TOPICS,
                 chunk_period: float = CHUNK_PERIOD):
        """Open the bag and start watching the graph for the topics."""
        super().__init__('recorder_node')
        self.bag = BagWriter(out, chunk_period)
        # in the node's namespace, and remapped as its subscriptions would be
        self._wanted = [self.resolve_topic_name(t) for t in topics]
        self._recording = {}
        self._types = {}
        self._mismatched = set()
        self._failure = None  # why writing stopped
        self._skipped = {}  # topics that cannot be recorded, with the reason
        self._dropped = 0
        self.lost = 0  # messages the middleware reports lost before they reached us
        self._out = out
        self._qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        # Its own status reports go to /diagnostics too, and are recorded with the rest.
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # The trajectory last: its reader is what the planner waits for, and discovery
        # announces a node's readers in the order they were made, so the planner knows the
        # others by then (and waits for the path's to match too).
        for topic in sorted(self._wanted, key=lambda t: t.endswith('/joint_trajectory')):
            msgtype = KNOWN_TYPES.get(topic.rsplit('/', 1)[-1])
            if msgtype is not None:
                self._subscribe(topic, msgtype)
        self._discover()
        self.create_timer(DISCOVERY_PERIOD, self._discover)
        self.create_timer(0.5 * chunk_period, self._flush_due)
        self.create_timer(STATUS_PERIOD, self._report_status)
        self.get_logger().info(f'recording {self._wanted} to {out}')

    def _report_status(self) -> None:
        missing = [t for t in self._wanted if t not in self._recording]
        counts = self.bag.counts
        values = [('bag', self._out), ('messages', str(sum(counts.values()))),
                  ('lost', str(self.lost))]
        values += [(f'messages.{t}', str(counts.get(t, 0))) for t in self._wanted]
        # Matched publishers per topic: from then on nothing they publish is lost.
        values += [(f'publishers.{t}', str(s.get_publisher_count()))
                   for t, s in self._recording.items()]
        level = DiagnosticStatus.OK
        missing = [t for t in missing if t not in self._skipped]
        message = f'recording {len(self._recording)} of {len(self._wanted)} topics'
        if missing:
            message += f'; waiting for {", ".join(missing)}'
        if self._skipped:
            level = DiagnosticStatus.WARN
            message += '; not recordable: ' + '; '.join(
                f'{t} ({why})' for t, why in self._skipped.items())
            values += [(f'skipped.{t}', why) for t, why in self._skipped.items()]
        if self._failure is not None:
            level = DiagnosticStatus.ERROR
            message = (f'recording stopped: {self._failure}; {self.dropped} messages '
                       'dropped since')
            values.append(('dropped', str(self.dropped)))
        self._diagnostics.publish(status_report(
            self.get_fully_qualified_name(), level, message, 'recorder', time.time_ns(),
            values))

    @property
    def failure(self) -> Optional[str]:
        """Why the recording stopped, or None while it runs."""
        return self._failure

    @property
    def dropped(self) -> int:
        """Messages received but not on disk: after a failure, or in a chunk it lost."""
        return self._dropped + self.bag.lost

    @property
    def skipped(self) -> dict:
        """Topics that cannot be recorded, with the reason."""
        return dict(self._skipped)

    def _subscribe(self, topic: str, msgtype: str) -> None:
        try:
            kind = message_class(msgtype)
            self.bag.add_topic(topic, msgtype)
        except Exception as error:  # noqa: B902 - a topic we cannot record is reported
            reason = f'{msgtype}: {type(error).__name__}: {error}'
            self._skipped[topic] = reason
            self.get_logger().error(f'not recording {topic} ({reason}); the other topics '
                                    'are recorded')
            return
        self._types[topic] = msgtype
        self._recording[topic] = self.create_subscription(
            kind, topic, lambda data, topic=topic: self._on_message(topic, data),
            self._qos, raw=True, event_callbacks=SubscriptionEventCallbacks(
                message_lost=lambda info, topic=topic: self._on_lost(topic, info)))
        self.get_logger().info(f'recording {topic} ({msgtype})')

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic not in self._wanted or not types:
                continue
            if topic in self._skipped:
                continue
            if topic in self._recording:
                if self._types[topic] not in types and topic not in self._mismatched:
                    self._mismatched.add(topic)
                    self.get_logger().warning(
                        f'{topic} is published as {types}, recorded as {self._types[topic]}:'
                        ' those messages are not recorded')
                continue
            if self._failure is None:
                self._subscribe(topic, types[0])

    def _on_message(self, topic: str, data: bytes) -> None:
        if self._failure is not None:
            self._dropped += 1
            return
        lost = self.bag.lost
        try:
            self.bag.write(topic, time.time_ns(), data)
        except Exception as error:  # noqa: B902 - a full disk must not stop the node
            if self.bag.lost == lost:  # not written at all (else counted with its chunk)
                self._dropped += 1
            self._fail(f'writing {topic} failed: {type(error).__name__}: {error}')

    def _flush_due(self) -> None:
        if self._failure is not None or self.bag.closed:
            return
        try:
            self.bag.tick()
        except Exception as error:  # noqa: B902 - a full disk must not stop the node
            self._fail(f'writing the bag failed: {type(error).__name__}: {error}')

    def _on_lost(self, topic: str, info) -> None:
        self.lost += info.total_count_change
        self.get_logger().warning(f'{info.total_count_change} message(s) on {topic} lost '
                                  'before they reached the recorder')

    def on_stop(self, executor: SingleThreadedExecutor) -> None:
        """Write what has arrived (``drain``); ``destroy_node`` then closes the bag."""
        if not drain(executor):
            self.get_logger().warning(f'the publishers were still sending '
                                      f'{DRAIN_DEADLINE:g} s after the stop; recorded until '
                                      'then')

    def close(self) -> None:
        """Close the bag (once); a disk that refuses is said, not raised."""
        try:
            self.bag.close()
        except Exception as error:  # noqa: B902 - a full disk: say so, exit cleanly
            self.get_logger().error(f'closing the bag failed: {error}')

    def destroy_node(self) -> None:
        """Close the bag on every way out, then leave the graph."""
        self.close()
        super().destroy_node()

    def _fail(self, reason: str) -> None:
        """Stop recording: log once, close the bag as far as the disk allows."""
        if self._failure is not None:
            return
        self._failure = reason
        self.get_logger().error(f'recording stopped: {reason}; the bag keeps what was '
                                'written before; the other nodes are not affected')
        self.close()


def drain(executor: SingleThreadedExecutor, deadline: float = DRAIN_DEADLINE) -> bool:
    """Run what is ready until nothing is (or ``deadline`` seconds have passed).

    The messages the middleware has received (and acknowledged) but the node has not taken
    yet are written before the bag closes.

    Returns:
        False if messages were still coming when the deadline passed.
    """
    end = time.monotonic() + deadline
    while time.monotonic() < end:
        worked = False
        try:
            while True:  # one zero-timeout wait yields each ready entity once
                handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=0.0)
                handler()
                handler.result()
                worked = True
        except TimeoutException:
            pass
        if not worked:
            return True
    return False


class Recording(NamedTuple):
    """What a recording run gave: exit status, counts on disk, failure, losses, skips."""

    status: int
    counts: dict
    failure: Optional[str]
    lost: int
    dropped: int = 0
    skipped: dict = {}


def record(out: str, topics: Sequence[str] = DEFAULT_TOPICS, args: Optional[list] = None,
           chunk_period: float = 0.5) -> Recording:
    """Record until SIGINT or SIGTERM, then write what has arrived and close the bag."""
    made = []

    def factory():
        made.append(RecorderNode(out, topics, chunk_period))
        return made[0]
    status = run_node(factory, 'recorder_node', args)
    if not made:  # the bag could not be created (said by run_node)
        return Recording(status, {}, None, 0)
    node = made[0]
    return Recording(status, dict(node.bag.counts), node.failure, node.lost, node.dropped,
                     node.skipped)


def main(argv: Optional[list] = None) -> int:
    """Entry point of ``recorder_node --out DIR [--topics T ...]``."""
    parser = argparse.ArgumentParser(prog='recorder_node', description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True, help='bag folder to create')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS))
    args, ros_args = parser.parse_known_args(argv)
    run = record(args.out, args.topics, ros_args)
    if run.status:
        return run.status
    print(f'recorder_node: wrote {sum(run.counts.values())} messages to {args.out}: '
          f'{run.counts}; lost before they reached the recorder: {run.lost}; received but '
          f'not written: {run.dropped}')
    for topic, reason in run.skipped.items():
        print(f'recorder_node: {topic} was not recorded: {reason}', file=sys.stderr)
    if run.failure is not None:
        print(f'recorder_node: the recording stopped early: {run.failure}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
