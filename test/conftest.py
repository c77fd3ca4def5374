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


"""Shared fixtures: every test process runs with DDS kept on this machine."""

import os

import pytest


#: Domain IDs a run may use (ROS 2: 0-101 on Linux), one per pytest-xdist worker.
DOMAINS = 102


def pytest_configure(config):
    """Refuse to run tests that could start ROS participants outside the isolation.

    Under pytest-xdist every worker gets a domain of its own (the run's plus the worker's
    number), so that the nodes of two tests running at once never see each other.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] != 'LOCALHOST':
        raise pytest.UsageError('ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST')
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    if worker.startswith('gw'):
        base = int(os.environ.get('ROS_DOMAIN_ID', '0'))
        os.environ['ROS_DOMAIN_ID'] = str((base + int(worker[2:])) % DOMAINS)


def pytest_runtest_setup(item):
    """Run tests that start ROS nodes only inside a private network namespace."""
    if item.get_closest_marker('ros') is None:
        return
    with open('/proc/net/dev', encoding='ascii') as stream:  # the interfaces of this netns
        interfaces = {line.split(':')[0].strip() for line in stream.readlines()[2:]}
    if interfaces != {'lo'}:
        pytest.fail(f'ROS tests must run in a network namespace with loopback only (found '
                    f'{sorted(interfaces)}): run them through make test', pytrace=False)


@pytest.fixture
def eac():
    """Return the paper's EAC path: b = 0.7 m, h = 0.025 m, eta = 0.5."""
    return {'start': (0.0, 0.0, 0.0), 'goal': (0.7, 0.0, 0.0), 'height': 0.025, 'eta': 0.5}


@pytest.fixture(scope='session', autouse=True)
def warm_kernels():
    """Load (in a fresh clone: compile) the compiled kernels once, before the first test.

    So that no test's time bound depends on whether it happens to run first.
    """
    from bspline_pnp.robots import kernels
    from bspline_pnp.robots.config import load_robot
    kernels.warm_up(load_robot())
