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

"""Figures in the manner of the paper, as PNG: from the planner offline, or from a bag.

* ``trajectory_figures``: Fig. 5 (norms of the Cartesian acceleration and jerk of the
  three trajectories, normalized b = 1, T = 1), Figs. 9-10 (joint acceleration and jerk of
  joints 1 and 3 against time on the robot, EAC at T = 0.25 s).
* ``bag_figures``: from a recorded bag, Fig. 5 from ``/planned_path`` (by differences),
  Figs. 9-10 from ``/joint_trajectory``, Fig. 12
  (estimated joint torques) from ``/joint_states`` and Fig. 13 (end-effector
  acceleration, horizontal and vertical) from ``/end_effector_acceleration``.
"""

from __future__ import annotations

import os
import sys
from typing import Optional

import numpy as np

LABELS = {'lame': 'Lamé curve', 'piecewise': 'Piecewise poly', 'bspline': 'B-spline'}
METHODS = ('lame', 'piecewise', 'bspline')


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    return pyplot


def _save(figure, folder: str, name: str, paths: list) -> None:
    figure.tight_layout()
    paths.append(os.path.join(folder, name))
    figure.savefig(paths[-1], dpi=110)
    _pyplot().close(figure)


def _joint_panels(pyplot, series, quantity: str, unit: str, joints=(0, 2)):
    """Figure with one panel per joint; series: list of (label, t, values (N, n))."""
    figure, axes = pyplot.subplots(len(joints), 1, figsize=(8, 3 * len(joints)), sharex=True)
    for axis, joint in zip(np.atleast_1d(axes), joints):
        for label, t, values in series:
            axis.plot(t, values[:, joint], label=label, lw=0.9)
        axis.set_ylabel(f'joint {joint + 1} {quantity} [{unit}]')
        axis.grid(True, alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel('time [s]')
    np.atleast_1d(axes)[0].legend()
    return figure


def trajectory_figures(folder: str, robot_name: str = 'delta', T: float = 0.25) -> list:
    """Write Figs. 5, 9 and 10 for the robot's EAC; return the paths."""
    from bspline_pnp.robots.plan import plan_for_robot
    from bspline_pnp.robots.config import load_robot
    from bspline_pnp.motion.timing import PAPER_LIMITS
    pyplot = _pyplot()
    os.makedirs(folder, exist_ok=True)
    robot = load_robot(robot_name)
    move = robot.reference_move
    plans = {m: plan_for_robot(robot, move['start'], move['goal'], move['height'],
                               PAPER_LIMITS, policy='paper', T=T, method=m,
                               enforce_limits=False) for m in METHODS}
    paths: list = []
    figure, axes = pyplot.subplots(1, 2, figsize=(10, 4))
    tau = np.linspace(0.0, 1.0, 1001)
    for method, result in plans.items():
        cartesian = result.cartesian
        s = cartesian.evaluate(tau * cartesian.T)
        scale = cartesian.T ** 2 / cartesian.frame.b, cartesian.T ** 3 / cartesian.frame.b
        axes[0].plot(tau, np.linalg.norm(s.acceleration, axis=1) * scale[0],
                     label=LABELS[method])
        axes[1].plot(tau, np.linalg.norm(s.jerk, axis=1) * scale[1], label=LABELS[method])
    for axis, name in zip(axes, ('acceleration', 'jerk')):
        axis.set_xlabel('normalized time tau')
        axis.set_ylabel(f'normalized {name} norm (b = 1, T = 1)')
        axis.grid(True, alpha=0.3)
    axes[0].legend()
    figure.suptitle('Fig. 5: acceleration and jerk of the three trajectories (EAC)')
    _save(figure, folder, 'fig05_acceleration_jerk.png', paths)
    for field, number, unit in (('acceleration', 9, 'rad/s^2'), ('jerk', 10, 'rad/s^3')):
        series = [(LABELS[m], r.joints.t, getattr(r.joints, field)) for m, r in plans.items()]
        figure = _joint_panels(pyplot, series, field, unit)
        figure.suptitle(f'Fig. {number}: joint {field} on {robot.name}, T = {T} s')
        _save(figure, folder, f'fig{number:02d}_joint_{field}.png', paths)
    return paths


#: What the bag figures use: the default topic names and their types. A topic is found by
#: its type, so that a namespaced cell (``/cell2/joint_states``) or a remapped topic
#: (``/cell1/joint_trajectory_controller/joint_trajectory``) gives the same figures.
BAG_TOPICS = {'planned_path': 'nav_msgs/msg/Path',
              'joint_trajectory': 'trajectory_msgs/msg/JointTrajectory',
              'joint_states': 'sensor_msgs/msg/JointState',
              'end_effector_acceleration': 'geometry_msgs/msg/AccelStamped'}


def find_topic(types: dict, name: str, msgtype: str, bag: str = '') -> Optional[str]:
    """Return the bag's topic for a default topic ``name`` of ``msgtype`` (None: none).

    The one topic of that type; of several, the one named ``name`` (in any namespace).

    Raises:
        InvalidRequestError: Several topics of that type, none or several named ``name``.
    """
    from bspline_pnp.common.errors import InvalidRequestError
    typed = sorted(t for t, kind in types.items() if kind == msgtype)
    if len(typed) <= 1:
        return typed[0] if typed else None
    named = [t for t in typed if t.rsplit('/', 1)[-1] == name]
    if len(named) == 1:
        return named[0]
    raise InvalidRequestError(f'{bag} topics of type {msgtype}', typed,
                              f'one, or one named {name} (a bag per cell)')


def read_bag(bag: str, topics: Optional[set] = None) -> tuple:
    """Return the bag's topic types and its messages by topic: (receipt time [ns], message).

    A bag cut short (its recorder killed) is read as far as it is readable, and what was
    lost is said on stderr in one line (``bag.read_messages``).
    """
    from bspline_pnp.ros.bag import read_messages
    from bspline_pnp.ros.conversions import deserialize
    from rosbags.serde import SerdeError
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    contents = read_messages(bag, topics)
    if contents.note:
        print(f'{bag}: {contents.note}', file=sys.stderr)
    out: dict = {}
    for topic, msgtype, timestamp, data in contents.messages:
        try:
            message = typestore.deserialize_cdr(data, msgtype)
        except (SerdeError, KeyError):  # rosbags refuses rclpy's serialization of some
            message = deserialize(data, msgtype)  # types (and knows fewer): rclpy reads them
        out.setdefault(topic, []).append((timestamp, message))
    return dict(contents.topics), out


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def bag_figures(bag: str, folder: str) -> list:
    """Write Figs. 5, 9, 10, 12 and 13 from a recorded bag; return the paths.

    Raises:
        InvalidRequestError: Nothing in the bag to draw a figure of (naming its topics), or
            several topics of a type the figures use (``find_topic``).
    """
    from bspline_pnp.common.errors import InvalidRequestError
    types, data = read_bag(bag)
    found = {name: find_topic(types, name, msgtype, bag) for name, msgtype in BAG_TOPICS.items()}

    def messages(name):
        return [m for _, m in data.get(found[name], [])]
    if not any(messages(name) for name in BAG_TOPICS):
        raise InvalidRequestError(f'{bag} topics', sorted(types) or 'none', 'messages of '
                                  f'one of the types {", ".join(BAG_TOPICS.values())}')
    pyplot = _pyplot()
    os.makedirs(folder, exist_ok=True)
    paths: list = []
    paths_recorded = messages('planned_path')
    if paths_recorded:
        figure, axes = pyplot.subplots(1, 2, figsize=(10, 4))
        for index, message in enumerate(paths_recorded):
            if len(message.poses) < 5:
                continue
            first = message.poses[0].header.stamp
            t = np.array([(p.header.stamp.sec - first.sec) + (p.header.stamp.nanosec
                                                              - first.nanosec) * 1e-9
                          for p in message.poses])
            position = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                 for p in message.poses])
            acceleration = np.gradient(np.gradient(position, t, axis=0), t, axis=0)
            jerk = np.gradient(acceleration, t, axis=0)
            axes[0].plot(t, np.linalg.norm(acceleration, axis=1), label=f'move {index + 1}')
            axes[1].plot(t, np.linalg.norm(jerk, axis=1), label=f'move {index + 1}')
        for axis, name, unit in zip(axes, ('acceleration', 'jerk'), ('m/s^2', 'm/s^3')):
            axis.set_xlabel('time [s]')
            axis.set_ylabel(f'{name} norm [{unit}]')
            axis.grid(True, alpha=0.3)
        axes[0].legend()
        figure.suptitle('Fig. 5: acceleration and jerk of the recorded paths (differences of '
                        'planned_path)')
        _save(figure, folder, 'fig05_bag_acceleration_jerk.png', paths)
    trajectories = messages('joint_trajectory')
    if trajectories:
        series_a, series_j = [], []
        for index, message in enumerate(trajectories):
            t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                          for p in message.points])
            acceleration = np.array([p.accelerations for p in message.points])
            jerk = np.gradient(acceleration, t, axis=0) if len(t) > 2 else acceleration * 0
            series_a.append((f'move {index + 1}', t, acceleration))
            series_j.append((f'move {index + 1}', t, jerk))
        for series, field, number, unit in ((series_a, 'acceleration', 9, 'rad/s^2'),
                                            (series_j, 'jerk', 10, 'rad/s^3')):
            figure = _joint_panels(pyplot, series, field, unit)
            figure.suptitle(f'Fig. {number}: joint {field} of the recorded trajectories')
            _save(figure, folder, f'fig{number:02d}_bag_joint_{field}.png', paths)
    states = messages('joint_states')
    if states:
        t = np.array([_stamp(m.header) for m in states])
        effort = np.array([m.effort for m in states])
        figure, axis = pyplot.subplots(figsize=(9, 4))
        for joint, name in enumerate(states[0].name):
            axis.plot(t - t[0], effort[:, joint], label=name, lw=0.9)
        axis.set_xlabel('time [s]')
        axis.set_ylabel('estimated joint torque [N m]')
        axis.grid(True, alpha=0.3)
        axis.legend()
        figure.suptitle('Fig. 12: joint torques (simulated, from joint_states)')
        _save(figure, folder, 'fig12_joint_torque.png', paths)
    accelerations = messages('end_effector_acceleration')
    if accelerations:
        t = np.array([_stamp(m.header) for m in accelerations])
        linear = np.array([[m.accel.linear.x, m.accel.linear.y, m.accel.linear.z]
                           for m in accelerations])
        figure, axes = pyplot.subplots(2, 1, figsize=(9, 5), sharex=True)
        axes[0].plot(t - t[0], np.hypot(linear[:, 0], linear[:, 1]) / 9.8, lw=0.8)
        axes[1].plot(t - t[0], linear[:, 2] / 9.8, lw=0.8)
        axes[0].set_ylabel('horizontal |a| [g]')
        axes[1].set_ylabel('vertical a [g]')
        axes[1].set_xlabel('time [s]')
        for axis in axes:
            axis.grid(True, alpha=0.3)
        figure.suptitle('Fig. 13: end-effector acceleration (simulated, from the bag)')
        _save(figure, folder, 'fig13_end_effector_acceleration.png', paths)
    return paths
