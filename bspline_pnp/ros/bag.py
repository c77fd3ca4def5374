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

"""Writing rosbag2 bags (MCAP storage, metadata.yaml) from serialized messages, ROS-free.

A thin layer over the ``rosbags`` library, which writes the MCAP file and the
``metadata.yaml`` that ``ros2 bag info`` and ``ros2 bag play`` read. What it adds:
chunks are closed and flushed to disk at least every ``chunk_period`` seconds, so that a
recording killed in the middle leaves an MCAP file readable up to its last complete
chunk; message counts per topic; and an explicit, idempotent ``close``.
"""

from __future__ import annotations

import pathlib
import time
from typing import Optional

from bspline_pnp.common.errors import InvalidRequestError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

#: rosbag2 metadata version written (read by ROS 2 Jazzy).
BAG_VERSION = 8


class BagWriter:
    """A rosbag2 bag being written (MCAP storage)."""

    def __init__(self, path: str, chunk_period: float = 0.5):
        """Create the bag folder ``path`` (it must not exist) and open its MCAP file."""
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise InvalidRequestError('bag folder', str(self.path), 'a path that does not exist')
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=BAG_VERSION,
                              storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict = {}
        self.counts: dict = {}
        self._chunk_period = chunk_period
        self._last_flush = time.monotonic()
        self.closed = False

    @property
    def topics(self) -> dict:
        """Message type of every topic added, by topic name."""
        return {topic: c.msgtype for topic, c in self._connections.items()}

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Add a topic of a ROS 2 Jazzy message type (e.g. 'sensor_msgs/msg/JointState')."""
        if topic in self._connections:
            return
        if msgtype not in self._typestore.types:
            raise InvalidRequestError(f'message type of {topic}', msgtype,
                                      'a ROS 2 Jazzy message type')
        self._connections[topic] = self._writer.add_connection(topic, msgtype,
                                                               typestore=self._typestore)
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write one CDR-serialized message received at ``timestamp_ns``."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self.counts[topic] += 1
        now = time.monotonic()
        if now - self._last_flush >= self._chunk_period:
            self.flush()
            self._last_flush = now

    def flush(self) -> None:
        """Close the open chunk and push the file to disk."""
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
        if storage is not None:
            storage.bio.flush()

    def close(self) -> Optional[pathlib.Path]:
        """Write the last chunk, the MCAP summary and metadata.yaml (idempotent)."""
        if self.closed:
            return None
        self.closed = True
        self._writer.close()
        return self.path / 'metadata.yaml'
