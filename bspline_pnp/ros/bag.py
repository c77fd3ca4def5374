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
chunks are closed and flushed to disk at least every ``chunk_period`` seconds (``tick``,
which the recorder calls on a timer, also when no message comes), so that a recording
killed in the middle leaves an MCAP file readable up to its last complete chunk; message
counts per topic of what has reached the disk (``counts``; what a failed flush lost is in
``lost``); and an explicit, idempotent ``close``.

``read_messages`` reads a bag back from its MCAP records alone (the ``mcap`` library), so
that a bag whose recorder was killed (no ``metadata.yaml``, a cut last chunk) is read as
far as it is readable, with a note of what was lost.
"""

from __future__ import annotations

import pathlib
import struct
import time
from typing import NamedTuple, Optional

from bspline_pnp.common.errors import InvalidRequestError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

#: rosbag2 metadata version written (read by ROS 2 Jazzy).
BAG_VERSION = 8
#: Longest a written message waits in the open chunk before it is on disk [s].
CHUNK_PERIOD = 0.5


class BagWriter:
    """A rosbag2 bag being written (MCAP storage)."""

    def __init__(self, path: str, chunk_period: float = CHUNK_PERIOD):
        """Create the bag folder ``path`` (it must not exist) and open its MCAP file."""
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise InvalidRequestError('bag folder', str(self.path), 'a path that does not exist')
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=BAG_VERSION,
                              storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict = {}
        self.counts: dict = {}  # messages on disk, per topic
        self._pending: dict = {}  # written into the open chunk, not flushed yet
        self.lost = 0  # messages of chunks that could not be written out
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
        self._pending[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write one CDR-serialized message received at ``timestamp_ns``."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self._pending[topic] += 1
        self.tick()

    def tick(self) -> None:
        """Flush if the open chunk is older than ``chunk_period`` (call it on a timer too)."""
        now = time.monotonic()
        if now - self._last_flush >= self._chunk_period:
            self._last_flush = now
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and push the file to disk; count its messages as written.

        Raises:
            OSError: The disk refused (its messages are counted in ``lost``).
        """
        storage = self._writer.storage
        try:
            if storage is not None and storage.chunk.bio.tell():
                storage.close_chunk()
            if storage is not None:
                storage.bio.flush()
        except BaseException:
            self._drop_pending()
            raise
        self._count_pending()

    def _count_pending(self) -> None:
        for topic, count in self._pending.items():
            self.counts[topic] += count
            self._pending[topic] = 0

    def _drop_pending(self) -> None:
        self.lost += sum(self._pending.values())
        self._pending = dict.fromkeys(self._pending, 0)

    def close(self) -> Optional[pathlib.Path]:
        """Write the last chunk, the MCAP summary and metadata.yaml (idempotent).

        Raises:
            OSError: The disk refused; ``counts`` then holds only what reached it.
        """
        if self.closed:
            return None
        self.closed = True
        try:
            self._writer.close()
        except BaseException:
            self._drop_pending()
            raise
        self._count_pending()
        return self.path / 'metadata.yaml'


class BagContents(NamedTuple):
    """What ``read_messages`` found in a bag.

    Attributes:
        topics: Message type of every topic, by topic name.
        messages: (topic, message type, receipt time [ns], CDR bytes), by receipt time.
        note: What was not readable ('' when the bag is whole).
    """

    topics: dict
    messages: list
    note: str


def read_messages(path: str, topics: Optional[set] = None) -> BagContents:
    """Read a bag's messages from its MCAP records, as far as they are readable.

    A bag whose recorder was killed has no ``metadata.yaml`` and may end in a cut chunk;
    every complete record before is read, and ``note`` says what was lost.

    Raises:
        InvalidRequestError: No bag folder, no MCAP file, or not one readable message.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    folder = pathlib.Path(path)
    if not folder.is_dir():
        raise InvalidRequestError('bag', str(path), 'an existing bag folder')
    files = sorted(folder.glob('*.mcap'))
    if not files:
        raise InvalidRequestError('bag', str(path), 'a bag folder with an .mcap file')
    schemas: dict = {}
    channels: dict = {}
    found: dict = {}
    messages: list = []
    notes = [] if (folder / 'metadata.yaml').exists() else [
        'no metadata.yaml (the recording did not end cleanly): read from the MCAP records']
    for file in files:
        with open(file, 'rb') as stream:
            try:
                for record in StreamReader(stream).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        channels[record.id] = (record.topic, schemas.get(record.schema_id, ''))
                        found[record.topic] = channels[record.id][1]
                    elif isinstance(record, Message) and record.channel_id in channels:
                        topic, msgtype = channels[record.channel_id]
                        if not topics or topic in topics:
                            messages.append((topic, msgtype, record.log_time, record.data))
            except (McapError, ValueError, EOFError, OSError, struct.error) as error:
                notes.append(f'{file.name} ends in a cut record ({type(error).__name__}); '
                             'what was written after its last complete chunk is lost')
    if not messages and notes:
        raise InvalidRequestError('bag', str(path), 'a bag with a readable message',
                                  '; '.join(notes))
    messages.sort(key=lambda m: m[2])
    return BagContents(found, messages, '; '.join(notes))
