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

"""Message conversions of the ROS layer, in one place: requests in, plans and reports out."""

from __future__ import annotations

import functools
import importlib
import struct
from typing import Optional, Sequence

from bspline_pnp.robots.serial_kernels import frozen
from bspline_pnp.robots.thinning import thin
from bspline_pnp.ros import cdr_kernels
from bspline_pnp.ros.pick_place import PlanOutcome, PoseRequest
from bspline_pnp.ros.schedule import Points
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

#: Kinds of the reports on /diagnostics, each named ``<node>: <kind>`` after the fully
#: qualified node that sent it (two cells are told apart), with hardware_id
#: ``<namespace>/<robot>``: one per plan request, one per move followed to its outcome,
#: one per trajectory the simulator executed or refused, and each node's periodic status.
DIAGNOSTIC_NAME = 'plan_pick_place'
EXECUTION_NAME = 'execution'
SIMULATOR_DIAGNOSTIC = 'simulation'
STATUS_NAME = 'status'
NANO = 1_000_000_000


def pose_request(message: PoseStamped) -> PoseRequest:
    """Frame, position and quaternion of a PoseStamped."""
    p, q = message.pose.position, message.pose.orientation
    return PoseRequest(message.header.frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


def pose_text(message: PoseStamped) -> str:
    """Write a compact, exact text of a request pose (for diagnostics and their matching)."""
    p, q = message.pose.position, message.pose.orientation
    return (f"frame '{message.header.frame_id}' position ({p.x!r}, {p.y!r}, {p.z!r}) "
            f'orientation ({q.x!r}, {q.y!r}, {q.z!r}, {q.w!r})')


def message_class(msgtype: str):
    """Return the rclpy message class of a type name ('sensor_msgs/msg/JointState')."""
    package, _, name = msgtype.rpartition('/')
    return getattr(importlib.import_module(package.replace('/', '.')), name)


def deserialize(data, msgtype: str):
    """Deserialize CDR bytes of a type name with rclpy."""
    return deserialize_message(bytes(data), message_class(msgtype))


def time_msg(nanoseconds: int) -> Time:
    """builtin_interfaces/Time of an integer number of nanoseconds."""
    return Time(sec=int(nanoseconds // NANO), nanosec=int(nanoseconds % NANO))


def duration_msg(seconds: float) -> Duration:
    """builtin_interfaces/Duration of seconds, rounded to the nanosecond."""
    total = int(round(seconds * NANO))
    return Duration(sec=total // NANO, nanosec=total % NANO)


def via_path(outcome: PlanOutcome, frame: str, start_ns: int,
             into: Optional[Path] = None) -> Path:
    """Build the response: P1..P5 stamped with the planned start plus their times.

    Args:
        outcome: The plan.
        frame: header.frame_id of the path and of its poses.
        start_ns: When the move starts [ns]: P1's stamp (the others add their times).
        into: A Path this function returned before, to fill again instead of building a
            new one (its poses are reused: a message's constructor costs several times its
            setters). The planner fills one per response, sent before the next request's
            callback runs.
    """
    plan = outcome.result.cartesian
    # round() halves to even, as np.rint in the writers of cdr_kernels
    stamps = [divmod(start_ns + round(t * NANO), NANO) for t in plan.via_times.tolist()]
    points = plan.via_points.tolist()
    if into is None or len(into.poses) != len(points):
        into = Path(poses=[PoseStamped() for _ in points])
    into.header.frame_id = frame
    into.header.stamp.sec, into.header.stamp.nanosec = divmod(int(start_ns), NANO)
    for pose, (sec, nanosec), p, q in zip(into.poses, stamps, points,
                                          np.asarray(outcome.via_orientation).tolist()):
        pose.header.frame_id = frame
        pose.header.stamp.sec, pose.header.stamp.nanosec = sec, nanosec
        position, orientation = pose.pose.position, pose.pose.orientation
        position.x, position.y, position.z = p
        orientation.x, orientation.y, orientation.z, orientation.w = q
    return into


def dense_path(outcome: PlanOutcome, frame: str, start_ns: int) -> bytes:
    """Serialize the planned Cartesian path at every sample (nav_msgs/Path, for RViz)."""
    samples = outcome.result.cartesian.samples
    return path_cdr(frame, start_ns, samples.t, samples.position, outcome.orientation)


def joint_trajectory(outcome: PlanOutcome, frame: str, stamp_ns: int,
                     effort: bool = False, point_tolerance: float = 0.0) -> bytes:
    """Serialize the JointTrajectory of a plan: its samples, the last one exactly at rest.

    Args:
        outcome: The plan.
        frame: header.frame_id.
        stamp_ns: header.stamp [ns]; 0 means "start on receipt" to a controller.
        effort: Whether the points carry the feed-forward torque; a
            joint_trajectory_controller without an 'effort' command interface refuses
            points with effort.
        point_tolerance: > 0: only the samples ``robots.thinning.thin`` keeps, so that
            the controller's quintic between them reproduces every sample within it.
    """
    return trajectory_cdr(outcome.result.joints.names, frame, stamp_ns,
                          trajectory_points(outcome, point_tolerance), effort)


def trajectory_points(outcome: PlanOutcome, point_tolerance: float = 0.0) -> Points:
    """Return the points of a plan's trajectory (see ``joint_trajectory``) as arrays."""
    joints = outcome.result.joints
    velocity, acceleration = np.array(joints.velocity), np.array(joints.acceleration)
    velocity[-1] = acceleration[-1] = 0.0
    keep = (None if point_tolerance <= 0.0 else
            thin(joints.t, joints.position, velocity, acceleration, point_tolerance))
    if keep is None or keep.size == joints.t.size:
        # every sample (the plan's arrays are read-only: kept as they are)
        return Points(np.asarray(joints.t), np.asarray(joints.position), velocity,
                      acceleration, np.asarray(joints.effort))
    return Points(np.asarray(joints.t)[keep], np.asarray(joints.position)[keep],
                  velocity[keep], acceleration[keep], np.asarray(joints.effort)[keep])


# Serialized messages -------------------------------------------------------------------
#
# A publisher takes the CDR bytes of its type as well as a message (rclpy's
# ``Publisher.publish(bytes)``), and a trajectory or path of hundreds of points costs
# milliseconds as Python messages (built, then converted for the middleware) but
# microseconds written here: little-endian CDR after the 4-byte encapsulation header, every
# field aligned to its size counted from the end of that header, a sequence as its uint32
# length then its elements, a string as its uint32 length with the terminating NUL then its
# bytes. The header fields are written here, the long sequences by the compiled writers of
# ``cdr_kernels``. Tests compare the bytes with rclpy's serialization (all but the
# padding, which rclpy leaves uninitialized).

_ENCAPSULATION = b'\x00\x01\x00\x00'


class _Writer:
    """Append CDR fields to a bytearray, keeping the alignment (see above)."""

    def __init__(self):
        self.data = bytearray(_ENCAPSULATION)

    def align(self, size: int) -> None:
        self.data.extend(bytes(-(len(self.data) - 4) % size))

    def u32(self, value: int) -> None:
        self.align(4)
        self.data.extend(_U32.pack(value))

    def stamp(self, nanoseconds: int) -> None:
        self.align(4)
        self.data.extend(_DURATION.pack(*divmod(int(nanoseconds), NANO)))

    def text(self, value: str) -> None:
        encoded = value.encode()
        self.u32(len(encoded) + 1)
        self.data.extend(encoded + b'\x00')


@functools.lru_cache(maxsize=16)
def _head(frame: str, names: Optional[tuple] = None) -> np.ndarray:
    """Return the CDR of a header's frame_id (and a JointTrajectory's joint_names) as bytes.

    What follows header.stamp in the message, for ``cdr_kernels``; cached, since a node
    publishes in one frame for one robot.
    """
    writer = _Writer()
    writer.stamp(0)  # the alignment of the message
    writer.text(frame)
    if names is not None:
        writer.u32(len(names))
        for name in names:
            writer.text(name)
    return np.frombuffer(bytes(writer.data[4 + 8:]), dtype=np.uint8)


@functools.lru_cache(maxsize=16)
def _frame_text(frame: str) -> np.ndarray:
    """Return a frame_id's bytes with their NUL, as the poses of a path carry it."""
    return np.frombuffer(frame.encode() + b'\x00', dtype=np.uint8)


def _rows(values) -> np.ndarray:
    return frozen(values)  # one argument type whatever the caller passed: see warm_up


def _empty(stamp_ns: int, head: np.ndarray) -> bytes:
    """Return a message whose sequence after the head is empty."""
    writer = _Writer()
    writer.stamp(stamp_ns)
    writer.data.extend(head.tobytes())
    writer.u32(0)
    return bytes(writer.data)


def trajectory_cdr(names: Sequence[str], frame: str, stamp_ns: int, points: Points,
                   effort: bool = False) -> bytes:
    """Serialize a trajectory_msgs/JointTrajectory of points (times from header.stamp)."""
    head = _head(frame, tuple(names))
    count = len(points.t)
    if not count:
        return _empty(stamp_ns, head)
    buffer, end = cdr_kernels.trajectory_message(
        head, int(stamp_ns), _rows(points.t), _rows(points.position), _rows(points.velocity),
        _rows(points.acceleration), _rows(points.effort if effort else np.empty((count, 0))))
    return buffer[cdr_kernels.LEAD:cdr_kernels.LEAD + end].tobytes()


def path_cdr(frame: str, start_ns: int, times, positions, quaternions) -> bytes:
    """Serialize a nav_msgs/Path: a pose at start_ns + each time, all in frame."""
    head = _head(frame)
    if not len(times):
        return _empty(start_ns, head)
    buffer, end = cdr_kernels.path_message(
        head, int(start_ns), _rows(times), _rows(positions), _rows(quaternions),
        _frame_text(frame))
    return buffer[cdr_kernels.LEAD:cdr_kernels.LEAD + end].tobytes()


def warm_up() -> None:
    """Compile (or load from numba's cache) the writers, for the argument types in use."""
    points = Points(np.array([0.0, 1.0]), *(np.zeros((2, 1)) for _ in range(4)))
    for effort in (False, True):
        trajectory_cdr(['joint'], 'base', 0, points, effort)
    path_cdr('base', 0, np.array([0.0, 1.0]), np.zeros((2, 3)), np.zeros((2, 4)))


def is_report(status: DiagnosticStatus, kind: str, node: str = '') -> bool:
    """Whether a status is a report of that kind (from that node, if one is given)."""
    sender, _, named = status.name.rpartition(': ')
    return named == kind and (not node or sender == node)


def _status(level: bytes, message: str, robot: str, values: Sequence[tuple[str, str]],
            kind: str = DIAGNOSTIC_NAME, node: str = '') -> DiagnosticStatus:
    sender = node or 'bspline_pnp'  # offline tools have no node
    return DiagnosticStatus(level=level, name=f'{sender}: {kind}', message=message,
                            hardware_id=f'{node.rpartition("/")[0]}/{robot}',
                            values=[KeyValue(key=k, value=v) for k, v in values])


def success_report(outcome: PlanOutcome, robot: str, stamp_ns: int, start: str,
                   goal: str, node: str = '', points: Optional[int] = None,
                   plan_id: int = 0) -> DiagnosticArray:
    """Build the per-plan report: lambda, k1, k2, T, binding limit, peaks, plan time.

    ``points``: how many points the published trajectory has (default: every sample).
    """
    result = outcome.result
    plan = result.cartesian
    values = [('start', start), ('goal', goal), ('node', node), ('lambda', f'{plan.lam:.6g}'),
              ('k1', f'{plan.k1:.6g}'), ('k2', f'{plan.k2:.6g}'), ('k_source', plan.k_source),
              ('T', f'{result.T:.6g}'),
              ('binding_limit', result.binding_limit),
              ('peak_acceleration', f'{plan.peaks[1]:.6g}'),
              ('peak_jerk', f'{plan.peaks[2]:.6g}'),
              ('u_overshoot', f'{plan.u_overshoot:.6g}'),
              ('shaping', plan.shaping), ('shaper_delay', f'{plan.shaper_delay:.6g}'),
              ('path_deviation', f'{plan.path_deviation:.6g}'),
              ('plan_time', f'{outcome.plan_time:.6g}'),
              ('samples', str(len(result.joints.t))),
              ('points', str(len(result.joints.t) if points is None else points)),
              ('start_source', outcome.start_source), ('plan_id', str(plan_id))]
    joints = result.joints
    for name, peak in zip(joints.names, np.max(np.abs(joints.effort), axis=0).tolist()):
        values.append((f'peak_torque.{name}', f'{peak:.6g}'))
    message = f'planned: T = {result.T:.4g} s set by {result.binding_limit}'
    if outcome.warnings:
        message += '; ' + '; '.join(outcome.warnings)
    level = DiagnosticStatus.WARN if outcome.warnings else DiagnosticStatus.OK
    return DiagnosticArray(header=Header(stamp=time_msg(stamp_ns)),
                           status=[_status(level, message, robot, values, node=node)])


def execution_report(outcome, robot: str, stamp_ns: int, node: str = '') -> DiagnosticArray:
    """Build the report of how a move ended (``execution.Outcome``), one per move."""
    level = {'executed': DiagnosticStatus.OK, 'superseded': DiagnosticStatus.WARN}.get(
        outcome.outcome, DiagnosticStatus.ERROR)
    values = [('plan_id', str(outcome.plan_id)), ('outcome', outcome.outcome),
              ('start', outcome.start), ('goal', outcome.goal), ('node', node),
              ('at', f'{outcome.at:.6g}'), ('joint', outcome.joint),
              ('error', f'{outcome.error:.6g}')]
    return DiagnosticArray(header=Header(stamp=time_msg(stamp_ns)), status=[_status(
        level, f'{outcome.outcome}: {outcome.detail}', robot, values, EXECUTION_NAME,
        node)])


def status_report(node: str, level: bytes, message: str, robot: str, stamp_ns: int,
                  values: Sequence[tuple[str, str]]) -> DiagnosticArray:
    """Build a periodic status report of a node (its fully qualified name)."""
    return DiagnosticArray(header=Header(stamp=time_msg(stamp_ns)), status=[
        _status(level, message, robot, values, STATUS_NAME, node)])


def failure_report(error: Exception, robot: str, stamp_ns: int, start: str,
                   goal: str, node: str = '') -> DiagnosticArray:
    """Build an ERROR report naming the failure and the request."""
    values = [('start', start), ('goal', goal), ('node', node), ('error', type(error).__name__),
              ('reason', str(error))]
    return DiagnosticArray(header=Header(stamp=time_msg(stamp_ns)), status=[_status(
        DiagnosticStatus.ERROR, f'planning failed: {error}', robot, values, node=node)])


def parameter_descriptor(spec) -> ParameterDescriptor:
    """Build the ROS descriptor of a parameter: description, unit, range, read-only."""
    text = spec.description + (f' [{spec.unit}]' if spec.unit else '') + f'; {spec.allowed}'
    descriptor = ParameterDescriptor(description=text, read_only=spec.read_only)
    if spec.kind in ('double', 'double_array'):
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'integer':
        descriptor.integer_range = [IntegerRange(from_value=int(spec.low),
                                                 to_value=int(spec.high), step=1)]
    return descriptor


def reference_from_message(message: JointTrajectory):
    """Build the simulator's Reference of a JointTrajectory.

    Positions are required in every point; velocities, accelerations and effort are
    either given in every point or in none (then zeros, and no effort).

    Raises:
        TrajectoryRejected: A point whose array has another length than joint_names
            (naming the point, the field and both lengths), or no points.
    """
    points = message.points
    times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                      for p in points])

    def column(field):
        return np.array([list(getattr(p, field)) for p in points], dtype=float)
    lengths = {field: np.array([len(getattr(p, field)) for p in points], dtype=np.int64)
               for field in _POINT_FIELDS}
    return _reference(message.joint_names, times, lengths, column)


#: The arrays of a JointTrajectoryPoint, in their serialized order.
_POINT_FIELDS = ('positions', 'velocities', 'accelerations', 'effort')
_U32 = struct.Struct('<I')
_DURATION = struct.Struct('<iI')


def trajectory_from_cdr(data: bytes):
    """Return (header.stamp [ns], Reference) of a serialized JointTrajectory.

    Reads the little-endian CDR the middleware delivers straight into arrays: a rclpy
    message costs about 25 us a point to deserialize and 10 us more to convert (a
    3,000-point trajectory 0.1 s), this a few microseconds. Another encoding, or bytes
    that do not parse, go through rclpy's deserialization. Raises as
    ``reference_from_message``.
    """
    parsed = _parse_trajectory(data) if data[:2] == b'\x00\x01' else None
    if parsed is None:
        message = deserialize_message(bytes(data), JointTrajectory)
        stamp = message.header.stamp.sec * NANO + message.header.stamp.nanosec
        return stamp, reference_from_message(message)
    stamp, names, times, lengths, starts = parsed
    octets = np.frombuffer(data, dtype=np.uint8)

    def column(field):
        count = int(lengths[field][0])
        where = 4 + starts[field][:, None] + np.arange(8 * count)
        return octets[where].view('<f8').reshape(len(times), count)
    return stamp, _reference(names, times, lengths, column)


def _parse_trajectory(data: bytes):
    """Locate a JointTrajectory's fields in little-endian CDR (None if it does not parse).

    Offsets count from the end of the 4-byte encapsulation header; a sequence of doubles
    that is not empty is aligned to 8 bytes.
    """
    size = len(data) - 4
    unpack = _U32.unpack_from

    def number(at):  # an aligned uint32, and where what follows starts
        at = (at + 3) & ~3
        return unpack(data, 4 + at)[0], at + 4

    def text(at):
        length, at = number(at)
        return bytes(data[4 + at:3 + at + length]).decode(), at + length
    try:
        sec, nanosec = _DURATION.unpack_from(data, 4)
        _, at = text(8)  # frame_id
        count, at = number(at)
        names = []
        for _ in range(min(count, size)):
            name, at = text(at)
            names.append(name)
        count, at = number(at)
        if count * 24 > size:  # each point takes at least 24 bytes
            return None
        lengths = {field: np.zeros(count, dtype=np.int64) for field in _POINT_FIELDS}
        starts = {field: np.zeros(count, dtype=np.int64) for field in _POINT_FIELDS}
        times = np.empty(count)
        fields = [(lengths[f], starts[f]) for f in _POINT_FIELDS]
        duration = _DURATION.unpack_from
        for k in range(count):
            for length_of, start_of in fields:
                at = (at + 3) & ~3
                length = unpack(data, 4 + at)[0]
                at += 4
                if length:
                    at = (at + 7) & ~7
                    length_of[k] = length
                    start_of[k] = at
                    at += 8 * length
            at = (at + 3) & ~3
            seconds, nanoseconds = duration(data, 4 + at)
            times[k] = seconds + nanoseconds * 1e-9
            at += 8
    except (struct.error, UnicodeDecodeError):
        return None
    if at > size:
        return None
    return sec * NANO + nanosec, names, times, lengths, starts


def _reference(names, times: np.ndarray, lengths: dict, column):
    """Check each point's array lengths, then build the Reference (see above)."""
    from bspline_pnp.simulation.closed_loop import Reference, TrajectoryRejected
    n = len(names)
    if not len(times):
        raise TrajectoryRejected('points', 0, '[1, inf)')
    values = {}
    for field in _POINT_FIELDS:
        given = lengths[field]
        if field != 'positions' and not given.any():
            values[field] = None
            continue
        wrong = np.flatnonzero(given != n)
        if len(wrong):
            k = int(wrong[0])
            raise TrajectoryRejected(
                f'points[{k}].{field} length', int(given[k]),
                f'{n} (one per joint_names)' + ('' if field == 'positions' else
                                                ', or empty in every point'))
        values[field] = column(field).reshape(len(times), n)
    zeros = np.zeros((len(times), n))
    return Reference(tuple(names), times, values['positions'],
                     zeros if values['velocities'] is None else values['velocities'],
                     zeros if values['accelerations'] is None else values['accelerations'],
                     values['effort'])


def joint_state(names, stamp_ns: int, position, velocity, effort) -> JointState:
    """Build a JointState: positions, velocities and estimated torques (effort)."""
    return JointState(header=Header(stamp=time_msg(stamp_ns)), name=list(names),
                      position=[float(v) for v in position],
                      velocity=[float(v) for v in velocity],
                      effort=[float(v) for v in effort])


def acceleration_message(frame: str, stamp_ns: int, linear) -> AccelStamped:
    """Build the end-effector acceleration message (linear part, base frame) [m/s^2]."""
    message = AccelStamped(header=Header(frame_id=frame, stamp=time_msg(stamp_ns)))
    message.accel.linear.x, message.accel.linear.y, message.accel.linear.z = (
        float(v) for v in linear)
    return message


def move_report(summary: dict, robot: str, stamp_ns: int, node: str = '') -> DiagnosticArray:
    """Build the per-move simulator report (torques, tracking, residual vibration)."""
    values = [('node', node)]
    values += [(f'peak_torque.{k}', f'{v:.6g}') for k, v in summary['peak_torque'].items()]
    values += [(f'rms_torque.{k}', f'{v:.6g}') for k, v in summary['rms_torque'].items()]
    for key in ('tracking_error_max', 'feed_forward_error_max', 'residual_u', 'residual_v',
                'T', 'window', 'saturated_steps'):
        values.append((key, f'{summary[key]:.6g}'))
    settle = summary['settle_time']
    values.append(('settle_time', 'not settled in the window' if settle is None
                   else f'{settle:.6g}'))
    saturated = summary['saturated_steps'] > 0
    message = (f'move done: residual vibration u {summary["residual_u"]:.3g} m/s^2, '
               f'v {summary["residual_v"]:.3g} m/s^2')
    if saturated:
        message += f'; torque clipped at its limit in {summary["saturated_steps"]} steps'
    level = DiagnosticStatus.WARN if saturated else DiagnosticStatus.OK
    return DiagnosticArray(header=Header(stamp=time_msg(stamp_ns)), status=[
        _status(level, message, robot, values, SIMULATOR_DIAGNOSTIC, node)])


def rejection_report(error: Exception, robot: str, stamp_ns: int,
                     node: str = '', what: str = 'trajectory rejected') -> DiagnosticArray:
    """Build an ERROR report for a trajectory the simulator refused (or a fault)."""
    values = [('node', node), ('error', type(error).__name__), ('reason', str(error))]
    return DiagnosticArray(header=Header(stamp=time_msg(stamp_ns)), status=[_status(
        DiagnosticStatus.ERROR, f'{what}: {error}', robot, values, SIMULATOR_DIAGNOSTIC,
        node)])
