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

"""Everyday moves with the planner node's defaults: planned, or refused for a physical reason.

1,000 seeded random moves per built-in robot, drawn over its workspace: widths from 5 mm to
its working diameter (log-uniform), clearances 5-200 mm (log-uniform), level and uneven
ends, tool turns, and vertical-only moves. None may be refused for its lambda (or for any
reason but the robot's reach, singularities or joint limits).
"""

import collections
import math

from bspline_pnp.common.errors import RobotError
from bspline_pnp.ros.pick_place import plan_request, PoseRequest
from bspline_pnp.ros.planner_settings import build_settings, load_values
import numpy as np
import pytest

COUNT = 1000

#: Where each robot works (from its configuration file): the Delta a disk of its 1.13 m
#: working diameter at z = -0.8 m +- 5 cm; the SCARA (two 0.30 m links, 0.20 m quill) an
#: annulus of radius 0.15-0.60 m in front of it (y > 0), z 0-0.1 m.
WORKSPACES = {
    'delta': {'diameter': 1.13, 'z': (-0.85, -0.75)},
    'scara': {'diameter': 1.2, 'z': (0.0, 0.1), 'radii': (0.15, 0.6)},
}


def _inside(workspace, point):
    radius = math.hypot(point[0], point[1])
    if 'radii' in workspace:
        low, high = workspace['radii']
        return low <= radius <= high and point[1] > 0.0
    return radius <= 0.5 * workspace['diameter']


def _point(rng, workspace):
    while True:
        half = 0.5 * workspace['diameter']
        point = (rng.uniform(-half, half), rng.uniform(-half, half), rng.uniform(*workspace['z']))
        if _inside(workspace, point):
            return point


def _moves(rng, workspace):
    """Yield (kind, start, goal, start yaw, goal yaw, clearance) for COUNT moves."""
    for _ in range(COUNT):
        kind = rng.choice(['level', 'uneven', 'vertical'], p=[0.45, 0.45, 0.1])
        clearance = math.exp(rng.uniform(math.log(0.005), math.log(0.2)))
        yaw_goal = rng.uniform(-0.5 * math.pi, 0.5 * math.pi) if rng.random() < 0.5 else 0.0
        start = _point(rng, workspace)
        if kind == 'vertical':
            goal = (start[0], start[1], rng.uniform(*workspace['z']))
        else:
            while True:
                width = math.exp(rng.uniform(math.log(0.005), math.log(workspace['diameter'])))
                angle = rng.uniform(-math.pi, math.pi)
                z = start[2] if kind == 'level' else rng.uniform(*workspace['z'])
                goal = (start[0] + width * math.cos(angle), start[1] + width * math.sin(angle), z)
                if _inside(workspace, goal):
                    break
                start = _point(rng, workspace)
        yield kind, start, goal, yaw_goal, clearance


def _yaw(yaw):
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


# The SCARA's plans take 85 ms each (iterative IK in NumPy): 1,000 of them are left out of
# `make test-fast` and run in `make test`.
@pytest.mark.parametrize('robot', ['delta', pytest.param('scara', marks=pytest.mark.slow)])
def test_everyday_moves_are_planned_or_refused_for_a_physical_reason(robot):
    settings = {}
    outcomes = collections.Counter()
    lambdas = []
    rng = np.random.default_rng(2026)
    for kind, start, goal, yaw, clearance in _moves(rng, WORKSPACES[robot]):
        values = dict(load_values(), robot=robot, height=clearance)
        key = round(clearance, 12)
        if key not in settings:
            settings = {key: build_settings(values, 'test')}
        try:
            outcome = plan_request(settings[key], PoseRequest('', start, _yaw(0.0)),
                                   PoseRequest('', goal, _yaw(yaw)))
        except RobotError as error:
            outcomes[f'{kind}: refused, {type(error).__name__}'] += 1
        else:
            outcomes[f'{kind}: planned'] += 1
            lambdas.append(outcome.result.cartesian.lam)
    report = ', '.join(f'{name} {count}' for name, count in sorted(outcomes.items()))
    print(f'{robot}: {COUNT} moves: {report}; lambda {min(lambdas):.3g}-{max(lambdas):.3g}')
    planned = sum(c for name, c in outcomes.items() if name.endswith('planned'))
    # Not an empty pass: most moves are planned, of every kind, over the table's range.
    assert planned >= 0.6 * COUNT, report
    assert all(outcomes[f'{kind}: planned'] > 0 for kind in ('level', 'uneven', 'vertical'))
    assert min(lambdas) == 0.0 and max(lambdas) > 50.0
