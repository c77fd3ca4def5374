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

"""A simulated run written as a rosbag2 bag without DDS (``simulate --bag DIR``).

The bag has the topics and types the nodes publish: ``/joint_trajectory``
(trajectory_msgs/JointTrajectory, the plan, at the start of the move),
``/joint_states`` (sensor_msgs/JointState, every ``state_period``),
``/end_effector_acceleration`` (geometry_msgs/AccelStamped, base frame, at every
simulation step: the accelerometer on the platform, optionally with white noise of a
given rms per component) and ``/diagnostics`` (the move report at the end of the window).
Messages are serialized by rclpy (CDR, as on the wire) and written by ``bag.BagWriter``
(MCAP storage, metadata.yaml), so ``plot``, ``identify`` and the MCAP readers read it.
"""

from __future__ import annotations

from typing import Optional

from bspline_pnp.ros import conversions
from bspline_pnp.ros.bag import BagWriter
from bspline_pnp.ros.pick_place import PlanOutcome
from bspline_pnp.simulation.closed_loop import base_frame_acceleration, MoveRecord
import numpy as np
from rclpy.serialization import serialize_message

TOPICS = {'/joint_trajectory': 'trajectory_msgs/msg/JointTrajectory',
          '/joint_states': 'sensor_msgs/msg/JointState',
          '/end_effector_acceleration': 'geometry_msgs/msg/AccelStamped',
          '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
#: Receipt time of the first message [ns] (the bag's clock starts here).
START_NS = 1_000_000_000


def end_effector_acceleration(record: MoveRecord) -> np.ndarray:
    """End-effector acceleration (K, 3) in the base frame of a move: rigid part and modes."""
    return base_frame_acceleration(record.tool_acceleration, record.u_axis,
                                   record.end_effector)


def write_run(path: str, robot, plan, record: MoveRecord, summary: dict,
              noise: float = 0.0, seed: Optional[int] = 0,
              state_period: float = 0.01) -> dict:
    """Write one simulated move as a bag; return the message counts per topic.

    Args:
        path: Bag folder to create (must not exist).
        robot: The robot (names and base frame).
        plan: The RobotPlan that was simulated.
        record: The simulator's record of the move and its window.
        summary: The simulator's summary of the move.
        noise: Accelerometer noise, rms per component [m/s^2], >= 0.
        seed: Seed of the noise.
        state_period: Period of /joint_states [s].
    """
    if not (np.isfinite(noise) and noise >= 0.0):
        from bspline_pnp.common.errors import InvalidRequestError
        raise InvalidRequestError('accelerometer noise', noise, '[0, inf) m/s^2')
    writer = BagWriter(path)
    try:
        for topic, msgtype in TOPICS.items():
            writer.add_topic(topic, msgtype)
        outcome = PlanOutcome(plan, np.zeros((5, 4)), (), 0.0)
        writer.write('/joint_trajectory', START_NS,
                     conversions.joint_trajectory(outcome, robot.base_frame, START_NS))
        acceleration = end_effector_acceleration(record)
        if noise > 0.0:
            acceleration = acceleration + np.random.default_rng(seed).normal(
                scale=noise, size=acceleration.shape)
        stamps = START_NS + np.round(np.asarray(record.t) * 1e9).astype(np.int64)
        every = max(1, int(round(state_period / (record.t[1] - record.t[0]))))
        for k, stamp in enumerate(stamps.tolist()):
            writer.write('/end_effector_acceleration', stamp, serialize_message(
                conversions.acceleration_message(robot.base_frame, stamp, acceleration[k])))
            if k % every == every - 1:
                writer.write('/joint_states', stamp, serialize_message(conversions.joint_state(
                    robot.joint_names, stamp, record.position[k], record.velocity[k],
                    record.torque[k])))
        report = conversions.move_report(summary, robot.name, int(stamps[-1]), 'simulate')
        writer.write('/diagnostics', int(stamps[-1]), serialize_message(report))
    finally:
        writer.close()
    return dict(writer.counts)
