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

"""Motions that arrive settled: shapers, shaped plans, modes in the robot file, settling."""

import json

from bspline_pnp.common.errors import ConfigurationError, InvalidRequestError, JointLimitError
from bspline_pnp.motion.planner import plan, retime, SHAPING_TOLERANCE
from bspline_pnp.motion.ppoly import PiecewisePolynomial
from bspline_pnp.motion.shaping import Mode, shape_curve, shaper, shapers_for
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.robots.config import load_robot
from bspline_pnp.robots.joint_timing import joint_cycle_time
from bspline_pnp.robots.model import JointLimit, JointLimits, JointMotion
from bspline_pnp.robots.plan import plan_for_robot, SHAPED_JOINT_TOLERANCE
from bspline_pnp.simulation.settings import build_config, load_values
from helpers import continuity_gaps, run_cli
import numpy as np
import pytest

EAC = ((-0.35, 0.0, -0.8), (0.35, 0.0, -0.8), 0.025)
HORIZONTAL, VERTICAL = Mode('horizontal', 20.0, 0.03), Mode('vertical', 30.0, 0.03)


@pytest.mark.parametrize('kind', ['zv', 'zvd', 'ei'])
def test_shapers_cancel_their_mode(kind):
    s = shaper(kind, HORIZONTAL)
    assert min(s.amplitudes) > 0.0 and sum(s.amplitudes) == pytest.approx(1.0, abs=1e-15)
    period = HORIZONTAL.damped_period
    assert s.delay == pytest.approx({'zv': 0.5, 'zvd': 1.0, 'ei': 1.0}[kind] * period)
    at_mode = float(s.vibration(np.array([20.0]), 0.03)[0])
    if kind == 'ei':
        assert 0.03 < at_mode < 0.06  # about the 5 % tolerance at the design frequency
    else:
        assert at_mode < 1e-12
    if kind == 'zvd':  # flat at the mode: insensitive to small frequency errors
        slope = (s.vibration(np.array([20.02]), 0.03) - s.vibration(np.array([19.98]), 0.03))
        assert abs(float(slope[0])) < 1e-5
    # 10 % off: ZVD and EI keep it small, ZV less so
    off = s.vibration(np.array([18.0, 22.0]), 0.03)
    assert np.all(off < {'zv': 0.2, 'zvd': 0.03, 'ei': 0.05}[kind])


def test_shaping_a_curve_is_the_exact_convolution_and_keeps_c3():
    base = plan(*EAC, PAPER_LIMITS).profile.curve
    shapers = (shaper('zvd', HORIZONTAL), shaper('zv', VERTICAL))
    new_breaks, coeffs, total = shape_curve(base.breaks, base.coeffs, shapers, 0.2)
    assert total == pytest.approx(0.2 + shapers[0].delay)
    shaped = PiecewisePolynomial.from_arrays(new_breaks, coeffs)
    t = np.linspace(0.0, total, 3001)
    expected = np.zeros((t.size, 2))
    for axis, s in enumerate(shapers):
        for amplitude, delay in zip(s.amplitudes, s.times):
            tau = np.clip((t - delay) / 0.2, 0.0, 1.0)
            expected[:, axis] += amplitude * base.evaluate(tau)[:, axis]
    np.testing.assert_allclose(shaped.evaluate(t / total), expected, atol=1e-14)
    # C3 at every break: the copies start and end at rest in velocity, acceleration, jerk
    assert np.all(continuity_gaps(shaped, 3) <= 1e-9)
    ends = shaped.sample(np.array([0.0, 1.0]), 3)
    np.testing.assert_allclose(ends[:, 1:], 0.0, atol=1e-9)


@pytest.mark.parametrize('kind', ['zv', 'zvd', 'ei'])
@pytest.mark.parametrize('goal_z', [-0.8, -0.75])
def test_a_shaped_plan_keeps_limits_rest_and_clearance(kind, goal_z):
    start, goal, height = EAC[0], (0.35, 0.0, goal_z), EAC[2]
    shapers = (shaper(kind, HORIZONTAL), shaper(kind, VERTICAL))
    unshaped = plan(start, goal, height, PAPER_LIMITS)
    result = plan(start, goal, height, PAPER_LIMITS, shapers=shapers)
    # T from the shaped move's own exact peaks: the binding limit is reached, not exceeded
    # (T within SHAPING_TOLERANCE of the shortest, so the acceleration within twice that)
    assert result.peaks[0] <= PAPER_LIMITS.v_max * (1 + 1e-9)
    assert PAPER_LIMITS.a_max * (1 - 2 * SHAPING_TOLERANCE) <= result.peaks[1] <= \
        PAPER_LIMITS.a_max * (1 + 1e-9)
    dense = result.evaluate(np.linspace(0.0, result.T, 20001))
    assert np.max(np.linalg.norm(dense.acceleration, axis=1)) <= PAPER_LIMITS.a_max * (1 + 1e-6)
    assert result.shaper_delay == pytest.approx(shapers[0].delay)
    assert unshaped.T < result.T < unshaped.T + result.shaper_delay
    # at rest at both ends in velocity, acceleration and jerk, at the pick and the place
    s = result.samples
    for values in (s.velocity, s.acceleration, s.jerk):
        assert np.max(np.abs(values[[0, -1]])) < 1e-8
    np.testing.assert_allclose(s.position[[0, -1]], [start, goal], atol=1e-12)
    # the clearance h above the higher end at mid-move
    middle = 0.5 * (result.T - result.shaper_delay) + float(np.dot(shapers[1].amplitudes,
                                                                   shapers[1].times))
    top = result.evaluate(np.array([middle])).position[0, 2]
    assert top == pytest.approx(max(start[2], goal_z) + height, abs=1e-12)
    summary = result.summary()
    assert summary['shaping'] == kind and summary['shaper_delay'] == result.shaper_delay
    assert 0.0 < summary['path_deviation'] < 0.02


def test_a_shaped_robot_plan_keeps_the_joint_limits():
    robot = load_robot('delta')
    move = robot.reference_move
    unshaped = plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS)
    shaped = plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS,
                            shaping='zvd')
    assert shaped.binding_limit == 'arm_1.torque'
    peak = shaped.joints.peaks()['arm_1']['torque']
    assert 90.0 * (1 - 2e-3) < peak <= 90.0  # the headroom'd limit, reached at the fixed point
    assert unshaped.T < shaped.T < unshaped.T + shaped.cartesian.shaper_delay
    with pytest.raises(InvalidRequestError, match='shaping'):
        plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS,
                       shaping='zvd', modes=())
    assert shapers_for('none', robot.modes) is None


@pytest.mark.parametrize('entry, needle', [
    ('{axis: diagonal, frequency: 20.0, damping: 0.03}', 'modes[0].axis'),
    ('{axis: horizontal, frequency: -1.0, damping: 0.03}', 'modes[0].frequency'),
    ('{axis: horizontal, frequency: 20.0, damping: 1.5}', 'modes[0].damping'),
    ('{axis: horizontal, frequency: 20.0, damping: 0.03, mass: 2}', 'modes[0].mass'),
])
def test_modes_in_the_robot_file_are_validated(tmp_path, entry, needle):
    robot = load_robot('delta')
    text = open(robot.config_file, encoding='utf-8').read()
    text = text[:text.index('modes:')] + f'modes:\n  - {entry}\n'
    path = tmp_path / 'robot.yaml'
    path.write_text(text)
    with pytest.raises(ConfigurationError) as error:
        load_robot(str(path))
    assert error.value.key == needle and str(path) in str(error.value)
    twice = text[:text.index('modes:')] + (
        'modes:\n  - {axis: vertical, frequency: 30, damping: 0.03}\n'
        '  - {axis: vertical, frequency: 31, damping: 0.03}\n')
    path.write_text(twice)
    with pytest.raises(ConfigurationError, match='one mode per axis'):
        load_robot(str(path))


def test_the_plant_defaults_to_the_robot_files_modes_and_the_file_can_differ():
    config = build_config(load_values(), 'test')
    compliance = config.simulation.compliance
    assert (compliance.frequency_u, compliance.frequency_v) == (20.0, 30.0)
    values = dict(load_values(), frequency_u=18.0, damping_u=0.05)
    compliance = build_config(values, 'test').simulation.compliance
    assert (compliance.frequency_u, compliance.damping_u, compliance.frequency_v) == (
        18.0, 0.05, 30.0)


def _simulate(*args):
    run = run_cli('simulate', '--json', *args)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def test_simulate_shaped_reports_settling_and_arrives_settled():
    unshaped, shaped = _simulate(), _simulate('--shaping', 'zvd')
    for data in (unshaped, shaped):
        for key in ('residual_u', 'residual_v', 'settle_time', 'T', 'saturated_steps',
                    'shaping', 'shaper_delay'):
            assert key in data
        assert data['saturated_steps'] == 0 and data['settle_time'] >= data['T']
    assert shaped['shaping'] == 'zvd' and shaped['shaper_delay'] == pytest.approx(0.05, rel=1e-3)
    # nominal plant: the shaped move's residual is at most 3 % of the unshaped one's
    assert shaped['residual_u'] <= 0.03 * unshaped['residual_u']
    assert shaped['residual_v'] <= 0.03 * unshaped['residual_v']
    assert shaped['settle_time'] < 0.5 * unshaped['settle_time']


def test_retime_builds_what_plan_with_that_T_builds():
    shapers = (shaper('zvd', HORIZONTAL), shaper('zvd', VERTICAL))
    reference = plan(*EAC, PAPER_LIMITS, shapers=shapers)
    again = retime(reference, reference.T * 1.07, PAPER_LIMITS)
    direct = plan(*EAC, PAPER_LIMITS, shapers=shapers, T=reference.T * 1.07)
    assert again.T == direct.T and again.binding_limit == 'given'
    np.testing.assert_array_equal(again.samples.position, direct.samples.position)
    assert again.peaks == direct.peaks and again.shaping == direct.shaping
    # an unshaped B-spline move is timed again: what plan with that T gives, bit for bit
    unshaped = retime(plan(*EAC, PAPER_LIMITS), 0.3, PAPER_LIMITS)
    direct = plan(*EAC, PAPER_LIMITS, T=0.3)
    assert unshaped.timing == direct.timing and unshaped.peaks == direct.peaks
    np.testing.assert_array_equal(unshaped.samples.jerk, direct.samples.jerk)
    np.testing.assert_array_equal(unshaped.via_points, direct.via_points)
    with pytest.raises(InvalidRequestError, match='a shaped plan'):
        retime(plan(*EAC, PAPER_LIMITS, method='piecewise'), 0.3, PAPER_LIMITS)
    with pytest.raises(InvalidRequestError, match='limit needs at least'):
        retime(reference, reference.T * 0.9, PAPER_LIMITS)


def test_the_joint_policy_shapes_at_its_own_joint_limit_T():
    # The joint-limit search of a shaped move has no Cartesian floor under the 'joint'
    # policy (it once kept the 1 s placeholder of the Cartesian reference).
    robot = load_robot('delta')
    move = robot.reference_move
    both = plan_for_robot(robot, move['start'], move['goal'], move['height'], PAPER_LIMITS,
                          shaping='zvd')
    joint = plan_for_robot(robot, move['start'], move['goal'], move['height'], policy='joint',
                           shaping='zvd')
    assert joint.binding_limit == both.binding_limit == 'arm_1.torque'
    assert joint.T == pytest.approx(both.T, rel=2 * SHAPED_JOINT_TOLERANCE)
    assert 90.0 * (1 - 2 * SHAPED_JOINT_TOLERANCE) < joint.joints.peaks()['arm_1']['torque'] \
        <= 90.0


def test_the_compiled_joint_timing_agrees_with_its_formulas():
    rng = np.random.default_rng(7)
    count, names = 301, ('a', 'b', 'c')
    t = np.linspace(0.0, 0.3, count)
    wave = np.sin(np.outer(t, [11.0, 17.0, 23.0]) + rng.uniform(0, 3, 3))
    motion = JointMotion(t, wave, 2.0 * wave, 30.0 * wave, 500.0 * wave)
    gravity = 5.0 * np.cos(np.outer(t, [3.0, 5.0, 7.0]))
    dynamic = 40.0 * wave ** 2 - 20.0
    limits = JointLimits(tuple(JointLimit(n, (-3.0, 3.0), 1.5, 50.0, 9e3 if i else None, 60.0)
                               for i, n in enumerate(names)))
    timing = joint_cycle_time(motion, dynamic, gravity, 0.3, limits)
    factors = {'velocity': np.abs(motion.velocity) / 1.5,
               'acceleration': np.sqrt(np.abs(motion.acceleration) / 50.0),
               'jerk': np.cbrt(np.abs(motion.jerk) / 9e3),
               'torque': np.sqrt(np.maximum(np.maximum(dynamic / (60.0 - gravity),
                                                       -dynamic / (60.0 + gravity)), 0.0))}
    for quantity, factor in factors.items():
        for j, name in enumerate(names):
            key = f'{name}.{quantity}'
            if quantity == 'jerk' and j == 0:
                assert key not in timing.bounds  # no jerk limit on that joint
                continue
            k = int(np.argmax(factor[:, j]))
            grid_max = 0.3 * factor[k, j]
            assert grid_max <= timing.bounds[key] <= grid_max * 1.01, key
    assert timing.T == pytest.approx(max(timing.bounds.values()) * (1 + 1e-4))
    with pytest.raises(JointLimitError, match='gravity alone'):
        joint_cycle_time(motion, dynamic, 70.0 + gravity, 0.3, limits)
