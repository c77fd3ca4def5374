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


"""The peers behind the side-by-side benchmark: TOPP-RA and chained Ruckig on our path."""

import math
import os
import subprocess
import sys

from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
from bspline_pnp.tools import peers
import numpy as np
import pytest

EAC = ((-0.35, 0.0, -0.8), (0.35, 0.0, -0.8), 0.025)


@pytest.fixture(scope='module')
def reference():
    return plan(*EAC, PAPER_LIMITS, period=1e-4)


def _on_curve(reference, move):
    """Largest distance [m] of the move's points from our curve (dense polyline)."""
    curve = reference.evaluate(np.linspace(0.0, reference.T, 20001)).position
    distance = np.empty(move.t.size)
    for i, point in enumerate(move.position):
        distance[i] = np.min(np.linalg.norm(curve - point, axis=1))
    return float(np.max(distance))


def test_figures_of_a_plan_match_its_exact_peaks(reference):
    figures = peers.figures(peers.from_plan(reference))
    assert figures['T'] == reference.T
    np.testing.assert_allclose([figures['v_max'], figures['a_max'], figures['j_max']],
                               reference.peaks, rtol=1e-4)
    length = reference.frame.b
    np.testing.assert_allclose(
        [figures['a_rms'] * reference.T ** 2 / length, figures['j_rms'] * reference.T ** 3
         / length], [reference.indices.a_rms, reference.indices.j_rms], rtol=1e-4)


def test_move_samples_give_the_u_progress_as_phase(reference):
    samples = peers.from_plan(reference).samples()
    np.testing.assert_allclose(samples.phase, reference.samples.phase, atol=1e-9)
    assert np.all(samples.yaw == 0.0)


def test_toppra_is_time_optimal_on_our_path_within_the_limits(reference):
    move = peers.toppra_move(reference, PAPER_LIMITS, 1e-4)
    figures = peers.figures(move)
    # Time-optimal on the same path: never slower than our timing, which keeps the limits.
    assert figures['T'] < reference.T
    # Its output is a cubic spline in time through its grid points: within 0.1 mm of the path.
    assert _on_curve(reference, move) < 1e-4
    np.testing.assert_allclose(move.position[[0, -1]], [EAC[0], EAC[1]], atol=1e-9)
    np.testing.assert_allclose(move.velocity[[0, -1]], 0.0, atol=1e-6)
    # Limits hold at TOPP-RA's grid points; its cubic-spline output may overshoot a little.
    assert figures['v_max'] <= PAPER_LIMITS.v_max * 1.01
    assert figures['a_max'] <= PAPER_LIMITS.a_max * 1.1


def test_toppra_with_a_duration_takes_exactly_that_long(reference):
    move = peers.toppra_move(reference, PAPER_LIMITS, 1e-3, T=0.25)
    # TOPPRAsd meets the duration in its LP over the grid points; the spline it then fits
    # through the grid lasts that long only up to the grid's discretization (measured
    # 0.2500016 s on the paper's k, 0.2499954 s on the default table's): 1e-4 says "the
    # duration asked for", not a rounding tolerance.
    assert move.T == pytest.approx(0.25, rel=1e-4)
    assert move.t[-1] == move.T
    np.testing.assert_allclose(move.position[-1], EAC[1], atol=1e-9)


def test_ruckig_chain_passes_the_via_points_with_our_states(reference):
    segments = peers.ruckig_segments(reference, PAPER_LIMITS, reference.peaks[2])
    ends = np.cumsum([0.0] + [s.duration for s in segments])
    move = peers.ruckig_move(reference, PAPER_LIMITS, 1e-4)
    assert move.T == pytest.approx(ends[-1])
    u_axis = np.array([1.0, 0.0, 0.0])
    ours = reference.evaluate(reference.via_times)
    for k, segment in enumerate(segments):
        position, velocity, acceleration = segment.at_time(segment.duration)
        np.testing.assert_allclose(position, [(ours.position[k + 1] - EAC[0]) @ u_axis,
                                              ours.position[k + 1, 2] - EAC[0][2]], atol=1e-9)
        np.testing.assert_allclose(velocity, [ours.velocity[k + 1] @ u_axis,
                                              ours.velocity[k + 1, 2]], atol=1e-6)
        np.testing.assert_allclose(acceleration, [ours.acceleration[k + 1] @ u_axis,
                                                  ours.acceleration[k + 1, 2]], atol=1e-5)
    # Per-axis limits: each axis keeps [v], [a] and the jerk limit (our peak jerk).
    local_velocity = np.stack([move.velocity @ u_axis, move.velocity[:, 2]], 1)
    local_acceleration = np.stack([move.acceleration @ u_axis, move.acceleration[:, 2]], 1)
    local_jerk = np.stack([move.jerk @ u_axis, move.jerk[:, 2]], 1)
    assert np.max(np.abs(local_velocity)) <= PAPER_LIMITS.v_max * (1 + 1e-9)
    assert np.max(np.abs(local_acceleration)) <= PAPER_LIMITS.a_max * (1 + 1e-9)
    assert np.max(np.abs(local_jerk)) <= reference.peaks[2] * (1 + 1e-9)
    # The sampled jerk is the derivative of the sampled acceleration.
    slope = np.diff(move.acceleration, axis=0) / np.diff(move.t)[:, None]
    middle = 0.5 * (move.jerk[1:] + move.jerk[:-1])
    assert np.median(np.abs(slope - middle)) < 1e-6 * reference.peaks[2]


def test_ruckig_at_a_duration_uses_the_smallest_jerk_that_fits(reference):
    T = 0.25  # noqa: N806
    move = peers.ruckig_move(reference, PAPER_LIMITS, 1e-4, T=T)
    assert move.T == pytest.approx(T, rel=1e-9)
    jerk = float(np.max(np.abs(np.stack([move.jerk[:, 0], move.jerk[:, 2]]))))
    total = sum(s.duration for s in peers.ruckig_segments(reference, PAPER_LIMITS, 0.98 * jerk,
                                                          T))
    assert total > T * (1 + 1e-9)  # 2 % less jerk no longer fits in T


def test_move_of_refuses_an_unknown_method():
    with pytest.raises(ValueError, match='toppra'):
        peers.move_of('spline', *EAC, PAPER_LIMITS, 1e-3)


def _bench():
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), 'bench'))
    try:
        import bench_peers
    finally:
        sys.path.pop(0)
    return bench_peers


def _row(name, jerk, joint_t, toppra_t, times):
    figures = {m: {'j_max': j, 'residual_u': 1.0, 'residual_v': 1.0, 'clipped': 0}
               for m, j in zip(('bspline', 'ruckig'), jerk)}
    own = {'bspline': {'T': 0.2}, 'bspline_joint': {'T': joint_t}, 'toppra': {'T': toppra_t}}
    return {'move': name, 'equal': figures, 'own': own,
            'time': {m: (t, t) for m, t in zip(('bspline', 'toppra', 'ruckig'), times)}}


@pytest.mark.parametrize('row, verdicts', [
    (_row('a', (1.0, 2.0), 0.21, 0.2, (1e-4, 2e-3, 2e-4)),
     ('**holds** (1 of 1', '**holds**', '**holds**', '**holds**')),
    (_row('b', (3.0, 2.0), 0.3, 0.2, (1e-3, 5e-3, 5e-4)),
     ('**fails** (0 of 1 moves; Ruckig (chained) lower on 1)', '**fails**',
      '**fails on some moves**', '**fails on some moves**'))])
def test_bench_claims_follow_the_numbers(row, verdicts):
    lines = _bench().claims([row])
    jerk, joint, toppra, chained = verdicts
    assert 'lowest peak jerk of all methods: ' + jerk in lines[0]
    assert "joint-limit T, cycle time within 20 % of TOPP-RA's: " + joint in lines[3]
    assert 'at least 10x faster than TOPP-RA: ' + toppra in lines[5]
    assert "no higher than Ruckig's with the same 1 kHz sampling: " + chained in lines[6]
    assert math.isfinite(float(lines[3].split('median ')[1].rstrip(').')))


def test_a_clipped_run_is_not_ranked():
    row = _row('c', (1.0, 2.0), 0.21, 0.2, (1e-4, 2e-3, 2e-4))
    row['equal']['bspline']['residual_u'] = 2.0  # worse than Ruckig's ...
    row['equal']['ruckig']['clipped'] = 12  # ... whose torque was clipped: invalid
    lines = _bench().claims([row])
    assert 'lowest residual vibration along u of all methods: **holds** (1 of 1' in lines[1]
    assert '1 clipped runs not ranked' in lines[1]
    row['equal']['ruckig']['clipped'] = 0
    assert '**fails**' in _bench().claims([row])[1]


def test_make_peers_runs_end_to_end_on_three_moves():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    run = subprocess.run([sys.executable, 'bench_peers.py', '--quick'], cwd=os.path.join(
        root, 'bench'), capture_output=True, text=True, timeout=600, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    out = run.stdout
    assert out.count('**') >= 14  # seven claims, each with a verdict
    for move in ('| EAC | 28.0 |', '| w0.1 h0.02 | 5.0 |', '| w0.1 h0.05 | 2.0 |'):
        assert move in out
    assert 'TOPP-RA' in out and 'Ruckig (chained)' in out and 'Planning time at 1 kHz' in out
