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
import time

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
    """Start a child in its own process group, so that nothing of it outlives a test."""
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ), start_new_session=True)


def stop_node(process, timeout=10.0):
    """Stop a node with SIGINT; return (exit status, stdout, stderr).

    Whatever is left of its process group afterwards (children of a bring-up) is killed.
    """
    if process.poll() is None:
        process.send_signal(2)
    if process.stdout is not None and process.stdout.closed:  # stopped and read before
        out, err = '', ''
    else:
        try:
            out, err = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            out, err = process.communicate()
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    return process.returncode, out, err


def spin_until(node, done, timeout):
    """Spin node until done() or the timeout [s]; return done()."""
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.02)
    return done()


def resident_memory(pid):
    """Resident set size of a process [bytes]."""
    with open(f'/proc/{pid}/status', encoding='ascii') as stream:
        for line in stream:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    raise RuntimeError(f'no VmRSS for pid {pid}')


def check_trajectory_contract(message, joint_names):
    """Check what ros2_control's joint_trajectory_controller requires of a topic message.

    Joint names as expected and unique; every point with one position per joint and
    velocities, accelerations and effort either empty or one per joint, all finite;
    time_from_start strictly increasing and not negative; the last point at rest.
    """
    names = list(message.joint_names)
    assert names == list(joint_names) and len(set(names)) == len(names)
    assert message.points, 'no points'
    n = len(names)
    times = []
    for point in message.points:
        assert len(point.positions) == n
        for field in (point.velocities, point.accelerations, point.effort):
            assert len(field) in (0, n)
            assert np.all(np.isfinite(np.asarray(field)))
        assert np.all(np.isfinite(np.asarray(point.positions)))
        times.append(point.time_from_start.sec + point.time_from_start.nanosec * 1e-9)
    assert times[0] >= 0.0
    assert np.all(np.diff(times) > 0.0), 'time_from_start must increase strictly'
    last = message.points[-1]
    assert list(last.velocities) == [0.0] * n
    assert list(last.accelerations) == [0.0] * n
    return np.array(times)
