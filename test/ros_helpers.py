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

"""Helpers of the tests that start ROS nodes: processes, spinning, the trajectory contract."""

import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

from bspline_pnp.ros.conversions import is_report, STATUS_NAME
import numpy as np
import rclpy

ROOT = pathlib.Path(__file__).resolve().parents[1]


def start_node(module, *ros_args):
    """Start a node of the package as a child process (stdout and stderr captured)."""
    command = [sys.executable, '-m', module]
    if ros_args:
        command += ['--ros-args', *ros_args]
    return start_process(command)


def start_process(command):
    """Start a child in its own process group, so that nothing of it outlives a test.

    Its output goes to temporary files, not pipes: a long-running node that logs more than
    a pipe holds (64 KiB) while nobody reads it would block in its logger.
    """
    out, err = (tempfile.TemporaryFile(mode='w+', encoding='utf-8') for _ in range(2))
    process = subprocess.Popen(command, cwd=ROOT, stdout=out, stderr=err, text=True,
                               env=dict(os.environ), start_new_session=True)
    process.output_files = (out, err)
    return process


def read_output(process):
    """Return (stdout, stderr) a child has written so far."""
    texts = []
    for stream in process.output_files:
        stream.flush()
        stream.seek(0)
        texts.append(stream.read())
    return tuple(texts)


def stop_node(process, timeout=10.0):
    """Stop a node with SIGINT; return (exit status, stdout, stderr).

    Whatever is left of its process group afterwards (children of a bring-up) is killed.
    """
    if process.poll() is None:
        process.send_signal(2)
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    out, err = read_output(process)
    return process.returncode, out, err


def spin_until(node, done, timeout):
    """Spin node until done() or the timeout [s]; return done()."""
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.02)
    return done()


def planner_has_state(statuses, planner='/planner_node'):
    """Whether the planner's latest status report among ``statuses`` has a robot state.

    A request from the robot's state needs it. The planner serves once its bounded wait for
    a first state (``state_wait``) is over, and Fast DDS can take longer than that to match
    its reader with the simulator's writer (a missed first announcement waits for the next
    one); a test node hearing the simulator is not the planner hearing it.
    """
    reports = [s for s in statuses if is_report(s, STATUS_NAME, planner)]
    return bool(reports) and any(v.key == 'joint_state' and v.value.startswith('joint state ')
                                 for v in reports[-1].values)


def resident_memory(pid):
    """Resident set size of a process [bytes]."""
    with open(f'/proc/{pid}/status', encoding='ascii') as stream:
        for line in stream:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    raise RuntimeError(f'no VmRSS for pid {pid}')


#: float epsilon, the controller's bound on the last point's velocity.
FLOAT_EPSILON = float(np.finfo(np.float32).eps)


def jtc_rejection(message, controller_joints, effort_interface=False, now_ns=None):
    """Why ros2_control's joint_trajectory_controller (Jazzy) would refuse a message, or None.

    The rules of its ``validate_trajectory_msg`` with default parameters
    (``allow_partial_joints_goal`` and ``allow_nonzero_velocity_at_trajectory_end`` false,
    ``allow_integration_in_goal_trajectories`` false), as read in ros2_controllers' source:
    every controller joint named and no other; at least one point; the last point's
    velocities within float epsilon of zero; a non-zero header.stamp must not end in the
    past; time_from_start strictly increasing; positions one per joint; velocities and
    accelerations empty or one per joint; no effort unless the controller has an 'effort'
    command interface.
    """
    names = list(message.joint_names)
    if len(names) != len(controller_joints):
        return "Joints on incoming trajectory don't match the controller joints."
    if not names:
        return 'Empty joint names on incoming trajectory.'
    if not message.points:
        return 'Empty trajectory received.'
    for name in names:
        if name not in controller_joints:
            return f"Incoming joint {name} doesn't match the controller's joints."
    for name, v in zip(names, message.points[-1].velocities):
        if abs(v) > FLOAT_EPSILON:
            return f'Velocity of last trajectory point of joint {name} is not zero: {v}'
    stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
    if stamp != 0 and now_ns is not None:
        last = message.points[-1].time_from_start
        if stamp + last.sec * 10**9 + last.nanosec < now_ns:
            return 'Received trajectory with non-zero start time that ends in the past'
    previous = None
    for i, point in enumerate(message.points):
        t = point.time_from_start.sec * 10**9 + point.time_from_start.nanosec
        if i > 0 and t <= previous:
            return f'Time between points {i - 1} and {i} is not strictly increasing'
        previous = t
        if len(point.positions) != len(names):
            return f'Mismatch between joint_names size and positions at point #{i}.'
        for field in ('velocities', 'accelerations'):
            if len(getattr(point, field)) not in (0, len(names)):
                return f'Mismatch between joint_names size and {field} at point #{i}.'
        if not effort_interface and len(point.effort):
            return ('Trajectories with effort fields are only supported for controllers '
                    "using the 'effort' command interface.")
    return None


def check_trajectory_contract(message, joint_names, effort_interface=False):
    """Check a topic message against joint_trajectory_controller's rules (``jtc_rejection``).

    Also: every value finite, time_from_start of the first point not negative, the last
    point exactly at rest in velocity and acceleration. Returns the times [s].
    """
    assert jtc_rejection(message, list(joint_names), effort_interface) is None
    names = list(message.joint_names)
    assert names == list(joint_names) and len(set(names)) == len(names)
    n = len(names)
    times = []
    for point in message.points:
        for field in (point.positions, point.velocities, point.accelerations, point.effort):
            assert np.all(np.isfinite(np.asarray(field)))
        times.append(point.time_from_start.sec + point.time_from_start.nanosec * 1e-9)
    assert times[0] >= 0.0
    last = message.points[-1]
    assert list(last.velocities) == [0.0] * n
    assert list(last.accelerations) == [0.0] * n
    return np.array(times)


def bag_messages(bag):
    """Return the raw messages of a bag by topic (read with rosbags)."""
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        out = {}
        for connection, _, data in reader.messages():
            out.setdefault(connection.topic, []).append(bytes(data))
    return out
