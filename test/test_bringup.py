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

"""`bspline-pnp bringup` and `bspline-pnp call`: the nodes as processes, and the client."""

import json
import signal
import subprocess
import sys
import time

from bspline_pnp.ros.pick_place import plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
import pytest
from ros_helpers import ROOT, start_process, stop_node

pytestmark = pytest.mark.ros


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'bspline_pnp.tools.cli', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _bringup():
    return start_process([sys.executable, '-m', 'bspline_pnp.tools.cli', 'bringup'])


def _call_when_up(*args):
    deadline = time.monotonic() + 60
    while True:
        out = _cli('call', *args, '--timeout', '10', '--json')
        if out.returncode != 3 or time.monotonic() > deadline:
            return out


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM])
def test_bringup_serves_the_client_and_stops_cleanly(stop_signal):
    process = _bringup()
    try:
        out = _call_when_up('--start', '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8')
        assert out.returncode == 0, out.stderr
        data = json.loads(out.stdout)
        assert data['status'] == 'planned' and data['via_points'] == 5
        settings = build_settings(load_values(), 'test')
        expected = plan_request(settings, PoseRequest('', (-0.35, 0, -0.8), (0, 0, 0, 1)),
                                PoseRequest('', (0.35, 0, -0.8), (0, 0, 0, 1))).result.T
        assert data['T'] == pytest.approx(expected, abs=2e-9)
        assert data['binding_limit'] == 'arm_1.torque'
        bad = _cli('call', '--start', '-0.35', '0', '-0.8', '--goal', '0', '0', '-1.5',
                   '--json')
        assert bad.returncode == 1
        failed = json.loads(bad.stdout)
        assert failed['status'] == 'failed' and failed['error'] == 'UnreachableError'
        process.send_signal(stop_signal)
        code, stdout, stderr = stop_node(process, timeout=30)
    finally:
        stop_node(process, timeout=30)  # on failure too: no node may outlive the test
    assert code == 0, stderr
    for name in ('planner_node', 'simulator_node'):
        assert f'started {name}' in stdout and f'{name} exited with status 0' in stdout


def test_call_without_a_service_times_out_with_status_3():
    out = _cli('call', '--start', '0', '0', '-0.8', '--goal', '0.3', '0', '-0.8', '--timeout',
               '1')
    assert out.returncode == 3
    assert 'timeout' in out.stdout


def test_call_refuses_bad_arguments_with_status_2():
    out = _cli('call', '--start', '0', '0', '--goal', '0.3', '0', '-0.8')
    assert out.returncode == 2 and 'start size' in out.stderr
    out = _cli('call', '--start', '0', '0', '-0.8', '--goal', '0.3', '0', '-0.8', '--timeout',
               '-1')
    assert out.returncode == 2 and 'timeout' in out.stderr
