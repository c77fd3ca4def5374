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


"""The bspline-pnp command-line tool: JSON keys, CSV output and exit codes."""

import csv
import json
import os
import pathlib
import re
import subprocess
import sys

from bspline_pnp.motion.lookup import default_table, load_table
from helpers import run_cli
import pytest


ROOT = pathlib.Path(__file__).resolve().parents[1]


run = run_cli


def test_the_console_entry_point_runs_as_a_process():
    # The one subprocess test of bspline-pnp: the module runs as a program, exit codes and
    # streams as a shell sees them (everything else is tested in-process).
    out = subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', 'lookup', '--lambda',
                          '1200'], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 2 and out.stdout == '' and out.stderr.count('\n') == 1
    out = subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', 'lookup', '--lambda',
                          '28', '--json'], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0
    assert json.loads(out.stdout)['k1'] == pytest.approx(default_table()(28.0)[0], abs=1e-12)


def test_profile_json():
    out = run('profile', '--k1', '0.31', '--k2', '0.12', '--lambda', '28', '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data['a_max'] == pytest.approx(9.0, rel=0.01)
    assert data['j_max'] == pytest.approx(84.0, rel=0.01)
    assert set(data) >= {'lambda', 'eta', 'k1', 'k2', 'v_max', 'a_max', 'a_rms', 'j_max', 'j_rms'}


def test_optimize_json():
    data = json.loads(run('optimize', '--lambda', '28', '--eta', '0.5', '--w-a', '0.5',
                          '--json').stdout)
    assert abs(data['k1'] - 0.31) <= 0.01 and 'F' in data


def test_lookup_and_domain_error():
    data = json.loads(run('lookup', '--lambda', '28', '--json').stdout)
    assert data['k1'] == pytest.approx(default_table()(28.0)[0], abs=1e-12)
    assert (data['lambda_min'], data['lambda_max']) == (0.0, 1000.0)
    assert json.loads(run('lookup', '--lambda', '28', '--table', 'paper', '--json').stdout)[
        'k1'] == pytest.approx(0.313, abs=1e-3)
    for args, domain in ((('--lambda', '1200'), '[0, 1000]'),
                         (('--lambda', '60', '--table', 'paper'), '[5, 42]')):
        out = run('lookup', *args)
        assert out.returncode == 2
        assert out.stderr.count('\n') == 1 and domain in out.stderr


def test_plan_json_and_csv(tmp_path):
    path = tmp_path / 'eac.csv'
    out = run('plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.025',
              '--csv', str(path), '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data['binding_limit'] == 'acceleration'
    assert data['T'] == pytest.approx(0.198, rel=0.01)
    with open(path, newline='') as stream:
        rows = list(csv.reader(stream))
    assert rows[0][:4] == ['t', 'px', 'py', 'pz'] and len(rows) == data['samples'] + 1
    assert float(rows[-1][0]) == pytest.approx(data['T'])


@pytest.mark.parametrize('args', [
    ('plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '-1'),
    ('plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.02',
     '--eta', '1.2'),
    ('plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.02',
     '--vmax', '0'),
    ('profile', '--k1', '1.5', '--k2', '0.1', '--lambda', '28'),
])
def test_bad_input_exits_non_zero_with_one_line(args):
    out = run(*args)
    assert out.returncode == 2
    assert out.stderr.strip().count('\n') == 0 and 'allowed range' in out.stderr


def test_negative_numbers_with_an_exponent_are_numbers():
    # as numpy prints them: argparse took -2.7e-17 for an unknown option
    out = run('plan', '--start', '0', '-2.7755575615628914e-17', '0', '--goal', '0.1', '0',
              '-1e-3', '--height', '0.02', '--json')
    assert out.returncode == 0, out.stdout + out.stderr
    assert json.loads(out.stdout)['T'] > 0.0
    assert run('plan', '--start', '0', '0', '0', '--goal', '0.1', '0', '0', '--height',
               '0.02', '-x').returncode == 2  # an option it does not have is still refused


def test_nan_on_the_command_line_is_refused():
    out = run('plan', '--start', 'nan', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.02')
    assert out.returncode == 2 and 'finite' in out.stderr


def test_lut_writes_a_table(tmp_path):
    path = tmp_path / 'lut.yaml'
    out = run('lut', '--kind', 'cubic', '--eta', '0.5', '--w-a', '0.5', '--lambda-min', '10',
              '--lambda-max', '20', '--count', '4', '--out', str(path), '--json')
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)['lambda_max'] == 20.0 and path.exists()
    nodes = tmp_path / 'nodes.yaml'
    out = run('lut', '--lambda-max', '5', '--count', '3', '--checks', '1', '--source', 'mine',
              '--out', str(nodes), '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert (data['kind'], data['nodes'], data['points']) == ('nodes', 3, 2)
    assert load_table(str(nodes)).data['source'] == 'mine'
    for args in (('--lambda-min', '1'), ('--kind', 'cubic', '--lambda-max', '5')):
        out = run('lut', *args, '--out', str(tmp_path / 'never.yaml'))
        assert out.returncode == 2 and 'lambda-min' in out.stderr


def test_reproduce_json():
    data = json.loads(run('reproduce', '--json').stdout)
    assert data['table1']['bspline']['a_max'] == pytest.approx(9.0, rel=0.01)
    assert data['eac_optimum']['F'] >= data['eac_optimum']['F_at_paper_k']


def test_console_script_is_installed_for_ros2_run():
    script = ROOT / '.venv' / 'lib' / 'bspline_pnp' / 'bspline-pnp'
    if not (ROOT / '.venv').exists():
        pytest.skip('not run from the make-built venv')
    assert script.exists() and os.access(script, os.X_OK)


def test_plan_for_the_default_delta_reports_joints_and_writes_joint_columns(tmp_path):
    path = tmp_path / 'delta.csv'
    out = run('plan', '--start', '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8',
              '--height', '0.025', '--robot', 'delta', '--csv', str(path), '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data['binding_limit'] == 'arm_1.torque' and data['robot'] == 'delta_default'
    assert set(data['joints']) == {'arm_1', 'arm_2', 'arm_3', 'tool_rotation'}
    assert set(data['joints']['arm_1']) == {'velocity', 'acceleration', 'jerk', 'torque'}
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == data['samples']
    assert {'q_arm_1', 'qd_arm_1', 'qdd_arm_1', 'tau_arm_1'} <= set(rows[0])
    assert max(abs(float(r['tau_arm_1'])) for r in rows) <= 100.0


def test_plan_robot_failures_exit_1_with_one_line():
    out = run('plan', '--start', '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8',
              '--height', '0.025', '--robot', 'delta', '--policy', 'paper')
    assert out.returncode == 1
    assert out.stderr.count('\n') == 1 and 'arm_1 torque' in out.stderr
    out = run('plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.025',
              '--robot', 'scara')
    # The base is reached only folded (elbow at pi): singular there, before the IK fails.
    assert out.returncode == 1 and out.stderr.count('\n') == 1
    assert re.search(r't = 0 s: task Jacobian singularity: measure \S+ is below the '
                     r'threshold 0.01', out.stderr)
    assert float(re.search(r'measure (\S+) is', out.stderr).group(1)) < 1e-6


@pytest.mark.parametrize('args, code, error', [
    (['plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.025',
      '--csv', '/nonexistent-folder/x.csv'], 2, 'FileNotFoundError'),
    (['lookup', '--lambda', '28', '--table', '/nonexistent/table.yaml'], 2,
     'ConfigurationError'),
    (['plan', '--start', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.025'], 2,
     'InvalidRequestError'),
    (['plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', 'x'], 2,
     'ArgumentError'),
    (['plan', '--start', '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8', '--height',
      '0.025', '--robot', 'delta', '--policy', 'paper'], 1, 'JointLimitError'),
])
def test_every_failure_is_one_line_or_one_json_object(args, code, error):
    out = run(*args)
    assert out.returncode == code, out.stderr
    assert out.stdout == '' and out.stderr.count('\n') == 1
    assert out.stderr.startswith('bspline-pnp')
    out = run(*args, '--json')
    assert out.returncode == code, out.stderr
    data = json.loads(out.stdout)
    assert data['status'] == ('invalid' if code == 2 else 'failed')
    assert data['error'] == error and data['message']
    out = run('plan', '--start', '0', '0', '0', '--goal', '0.7', '0', '0', '--height', '0.025',
              '--robot', 'no_such_robot')
    assert out.returncode == 2 and 'no_such_robot' in out.stderr


def test_plot_without_a_bag_draws_the_trajectory_figures(tmp_path):
    out = run('plot', '--out', str(tmp_path), '--json')
    assert out.returncode == 0, out.stderr
    names = sorted(pathlib.Path(p).name for p in json.loads(out.stdout)['figures'])
    assert names == ['fig05_acceleration_jerk.png', 'fig09_joint_acceleration.png',
                     'fig10_joint_jerk.png']
    assert run('plot', str(tmp_path / 'missing'), '--out', str(tmp_path)).returncode == 2


def test_warm_up_loads_the_kernels_of_both_robots():
    out = run_cli('warm-up', '--json')
    data = json.loads(out.stdout)
    assert out.returncode == 0 and data['robots'] == ['delta', 'scara']
    assert all(seconds >= 0.0 for seconds in data['seconds'].values())
    out = run_cli('warm-up', '--robot', 'delta', '--json')
    assert out.returncode == 0 and list(json.loads(out.stdout)['seconds']) == ['delta']
