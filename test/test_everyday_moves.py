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

from bspline_pnp.tools.everyday import COUNT, survey
import pytest


@pytest.mark.parametrize('robot', ['delta', 'scara'])
def test_everyday_moves_are_planned_or_refused_for_a_physical_reason(robot):
    result = survey(robot)
    outcomes, lambdas = result.outcomes, result.lambdas
    report = ', '.join(f'{name} {count}' for name, count in sorted(outcomes.items()))
    print(f'{robot}: {COUNT} moves: {report}; lambda {min(lambdas):.3g}-{max(lambdas):.3g}')
    refused = {name.split(', ')[1] for name in outcomes if 'refused' in name}
    physical = {'JointLimitError', 'SingularityError', 'BranchFlipError', 'UnreachableError',
                'IKConvergenceError'}
    assert refused <= physical, report  # never DomainError (lambda) or anything else
    # Not an empty pass: most moves are planned, of every kind, over the table's range.
    assert result.planned >= 0.6 * COUNT, report
    assert all(outcomes[f'{kind}: planned'] > 0 for kind in ('level', 'uneven', 'vertical'))
    assert min(lambdas) == 0.0 and max(lambdas) > 50.0
