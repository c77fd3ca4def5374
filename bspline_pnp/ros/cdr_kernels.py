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

"""Compiled writers of the CDR records of the two long sequences the planner publishes.

``conversions.trajectory_cdr`` and ``conversions.path_cdr`` give these the CDR of the
message's fixed header fields (``head``, cached) and the arrays; ``trajectory_message`` and
``path_message`` write the whole message, field by field in CDR order: little-endian, each
field aligned to its size counted from the end of the 4-byte encapsulation header, a
sequence as its uint32 length then its elements. The padding stays zero.

The message starts 4 bytes into a zeroed, 8-byte aligned buffer (``buffer``): a field that
CDR aligns to its size then lies at an address aligned to it, so it is stored through a
uint32 or float64 view of the buffer (``words``, ``doubles``) in one store. Offsets
(``at``) count from the message's first byte.
"""

from __future__ import annotations

import numba
import numpy as np

NANO = 1_000_000_000
#: Where the message starts in the buffer.
LEAD = 4


@numba.njit(cache=True, inline='always')
def _align(at, size):
    return at + (-(at - 4)) % size


@numba.njit(cache=True, inline='always')
def _u32(words, at, value):
    at = _align(at, 4)
    words[(at + LEAD) >> 2] = value
    return at + 4


@numba.njit(cache=True, inline='always')
def _doubles(words, doubles, at, values, k):
    """Write row k of values as a sequence of doubles; return where it ends."""
    n = values.shape[1]
    at = _u32(words, at, n)
    if n:
        at = _align(at, 8)
        first = (at + LEAD) >> 3
        for j in range(n):
            doubles[first + j] = values[k, j]
        at += 8 * n
    return at


@numba.njit(cache=True, inline='always')
def _time(words, at, nanoseconds):
    """Write builtin_interfaces Time or Duration (int32 sec, uint32 nanosec)."""
    sec = nanoseconds // NANO
    at = _u32(words, at, np.uint32(sec & 0xFFFFFFFF))
    return _u32(words, at, np.uint32(nanoseconds - sec * NANO))


@numba.njit(cache=True)
def write_points(words, doubles, at, t, position, velocity, acceleration, effort):
    """Write the JointTrajectoryPoint records (effort: (N, n), or (N, 0) for none)."""
    for k in range(t.size):
        at = _doubles(words, doubles, at, position, k)
        at = _doubles(words, doubles, at, velocity, k)
        at = _doubles(words, doubles, at, acceleration, k)
        at = _doubles(words, doubles, at, effort, k)
        at = _time(words, at, np.int64(np.rint(t[k] * 1e9)))
    return at


@numba.njit(cache=True)
def write_poses(buffer, words, doubles, at, start_ns, t, position, quaternion, frame):
    """Write the PoseStamped records: stamps start_ns + t, frame_id (with its NUL) frame."""
    size = frame.size
    for k in range(t.size):
        at = _time(words, at, start_ns + np.int64(np.rint(t[k] * 1e9)))
        at = _u32(words, at, size)
        buffer[at + LEAD:at + LEAD + size] = frame
        at = _align(at + size, 8)
        first = (at + LEAD) >> 3
        for j in range(3):
            doubles[first + j] = position[k, j]
        for j in range(4):
            doubles[first + 3 + j] = quaternion[k, j]
        at += 56
    return at


@numba.njit(cache=True)
def _message(head, stamp_ns, size):
    """Return a zeroed buffer for a message of at most size bytes, its views and its start.

    The start is the encapsulation header, the stamp (header.stamp at offset 4) and the
    bytes ``head`` that follow it; returns (buffer, words, doubles, where the head ends).
    """
    doubles = np.zeros((LEAD + size + 7) // 8)
    buffer = doubles.view(np.uint8)
    words = doubles.view(np.uint32)
    buffer[LEAD + 1] = 1  # encapsulation: CDR, little-endian
    at = _time(words, 4, stamp_ns)
    buffer[LEAD + at:LEAD + at + head.size] = head
    return buffer, words, doubles, at + head.size


@numba.njit(cache=True)
def trajectory_message(head, stamp_ns, t, position, velocity, acceleration, effort):
    """Write a whole JointTrajectory; return (buffer, end): it is ``buffer[LEAD:LEAD + end]``.

    header.stamp is ``stamp_ns``, ``head`` is the CDR of its frame_id and joint_names (what
    follows the stamp), then the points (effort (N, 0) for none).
    """
    count, n = position.shape
    buffer, words, doubles, at = _message(head, stamp_ns, 16 + head.size + 4 +
                                          count * (4 * (12 + 8 * n) + 12))
    at = _u32(words, at, count)
    return buffer, write_points(words, doubles, at, t, position, velocity, acceleration,
                                effort)


@numba.njit(cache=True)
def path_message(head, stamp_ns, t, position, quaternion, frame):
    """Write a whole nav_msgs/Path; return (buffer, end) as ``trajectory_message`` does.

    header.stamp is ``stamp_ns``, ``head`` the CDR of its frame_id, then a pose per sample
    (stamped stamp_ns + t, with the frame_id ``frame``, NUL included).
    """
    count = t.size
    buffer, words, doubles, at = _message(head, stamp_ns, 16 + head.size + 4 +
                                          count * (24 + frame.size + 56))
    at = _u32(words, at, count)
    return buffer, write_poses(buffer, words, doubles, at, stamp_ns, t, position, quaternion,
                               frame)
