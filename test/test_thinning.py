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

"""Fewer trajectory points (point_tolerance): the controller's quintic reproduces the plan."""

from bspline_pnp.common.errors import ConfigurationError
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.plan import plan_for_robot
from bspline_pnp.robots.thinning import quintic, thin
from bspline_pnp.ros import conversions
from bspline_pnp.ros.pick_place import plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
from bspline_pnp.simulation.closed_loop import sample_reference, Simulator, summarize
from bspline_pnp.simulation.settings import build_config, load_values as simulator_values
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from ros_helpers import jtc_rejection
from trajectory_msgs.msg import JointTrajectory


def _controller_interpolation(t, q, qd, qdd, keep, times):
    """Positions at times by the joint_trajectory_controller's quintic between kept points."""
    span = np.clip(np.searchsorted(t[keep], times, side='right') - 1, 0, len(keep) - 2)
    a, b = keep[span], keep[span + 1]
    return quintic(times, t[a], t[b], q[a], qd[a], qdd[a], q[b], qd[b], qdd[b])[0]


@pytest.mark.parametrize('robot_name, start, goal, height', [
    ('delta', (-0.35, 0.0, -0.8, 0.0), (0.35, 0.0, -0.8, 1.0), 0.025),
    ('delta', (0.1, 0.2, -0.85, 0.0), (-0.3, -0.1, -0.75, -2.0), 0.05),
    ('scara', (0.35, 0.2, 0.05, 0.0), (0.1, 0.45, 0.1, 0.5), 0.03)])
@pytest.mark.parametrize('tolerance', [1e-6, 1e-4, 1e-3])
def test_the_kept_points_reproduce_every_sample_within_the_tolerance(robot_name, start, goal,
                                                                     height, tolerance):
    robot = load_robot(robot_name)
    limits = PAPER_LIMITS if robot_name == 'delta' else None
    joints = plan_for_robot(robot, start, goal, height, limits,
                            policy='both' if limits else 'joint', period=5e-4).joints
    t, q, qd, qdd = joints.t, joints.position, joints.velocity, joints.acceleration
    keep = thin(t, q, qd, qdd, tolerance)
    assert keep[0] == 0 and keep[-1] == len(t) - 1 and np.all(np.diff(keep) > 0)
    assert len(keep) < len(t) / 10  # far fewer points
    error = np.abs(_controller_interpolation(t, q, qd, qdd, keep, t) - q)
    assert np.max(error) <= tolerance
    # and not pointlessly many: dropping any kept interior point breaks the tolerance
    for drop in range(1, len(keep) - 1):
        fewer = np.delete(keep, drop)
        assert np.max(np.abs(_controller_interpolation(t, q, qd, qdd, fewer, t) - q)) > \
            tolerance
    assert np.array_equal(thin(t, q, qd, qdd, 0.0), np.arange(len(t)))


def test_a_thinned_trajectory_keeps_the_controller_rules_and_executes_alike():
    settings = build_settings(load_values(), 'test')
    outcome = plan_request(settings, PoseRequest('', (-0.35, 0.0, -0.8), (0, 0, 0, 1)),
                           PoseRequest('', (0.35, 0.0, -0.8), (0, 0, 0, 1)))
    full, thinned = (deserialize_message(conversions.joint_trajectory(
        outcome, 'base_link', 0, point_tolerance=tolerance), JointTrajectory)
        for tolerance in (0.0, 1e-5))
    assert len(thinned.points) < len(full.points) / 10
    names = list(settings.robot.joint_names)
    assert jtc_rejection(thinned, names) is None
    assert thinned.points[-1] == full.points[-1] and thinned.points[0] == full.points[0]
    report = conversions.success_report(outcome, 'delta', 0, 's', 'g', points=9)
    values = {kv.key: kv.value for kv in report.status[0].values}
    assert values['points'] == '9' and values['samples'] == str(len(full.points))
    # The simulator interpolates the sparse points as the controller does: the same move.
    config = build_config(simulator_values(), 'test')
    runs = []
    for message in (full, thinned):
        reference = conversions.reference_from_message(message)
        record = Simulator(config.robot, config.simulation, reference.position[0]).execute(
            reference)
        runs.append((reference, record, summarize(record, names, config.simulation)))
    (ref_full, rec_full, sum_full), (ref_thin, rec_thin, sum_thin) = runs
    t = np.linspace(0.0, ref_full.duration, 2001)
    gap = np.abs(sample_reference(ref_thin, t)[0] - sample_reference(ref_full, t)[0])
    assert np.max(gap) <= 1e-5 * 1.01  # between samples too, as interpolation errors go
    assert np.max(np.abs(rec_thin.position - rec_full.position)) < 2e-5
    assert sum_thin['residual_u'] == pytest.approx(sum_full['residual_u'], rel=0.02)


def test_fewer_points_need_points_without_effort():
    values = dict(load_values(), point_tolerance=1e-4, effort='feed_forward')
    with pytest.raises(ConfigurationError, match='point_tolerance'):
        build_settings(values, 'test')
    assert build_settings(dict(values, effort='none'), 'test').point_tolerance == 1e-4
