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


"""The paper's published figures as regression values (EAC: lambda = 28, eta = 0.5)."""

from bspline_pnp.motion.lookup import paper_table
from bspline_pnp.motion.optimizer import optimize, optimize_many
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
import numpy as np
import pytest


@pytest.mark.parametrize('method, k, a_max, j_max, tolerance', [
    ('bspline', (0.31, 0.12), 9.0, 84.0, 0.01),
    ('piecewise', None, 13.69, 132.48, 0.005),  # issue: within 0.5 % (was 129.2 with v over T/2)
    ('lame', None, 7.8, 242.1, 0.03),
])
def test_table1_indices(eac, method, k, a_max, j_max, tolerance):
    result = plan(eac['start'], eac['goal'], eac['height'], PAPER_LIMITS, eta=eac['eta'],
                  method=method, k=k)
    assert result.indices.a_max == pytest.approx(a_max, rel=tolerance)
    assert result.indices.j_max == pytest.approx(j_max, rel=tolerance)


@pytest.mark.parametrize('method, k, cycle', [
    ('bspline', (0.31, 0.12), 0.198), ('piecewise', None, 0.245), ('lame', None, 0.185)])
def test_cycle_times_of_section4(eac, method, k, cycle):
    result = plan(eac['start'], eac['goal'], eac['height'], PAPER_LIMITS, eta=eac['eta'],
                  method=method, k=k)
    assert result.T == pytest.approx(cycle, rel=0.01)
    assert result.binding_limit == 'acceleration'


def test_eac_cycle_time_with_the_table_lookup(eac):
    for table, source in ((paper_table(), 'paper'), (None, 'default')):
        result = plan(eac['start'], eac['goal'], eac['height'], PAPER_LIMITS, eta=eac['eta'],
                      table=table)
        assert result.T == pytest.approx(0.198, rel=0.01)
        assert result.k_source == source


def test_optimizer_finds_the_paper_optimum():
    result = optimize(28.0, 0.5, 0.5)
    assert abs(result.k1 - 0.31) <= 0.01
    assert abs(result.k2 - 0.12) <= 0.02
    assert result.F >= result.objective(0.31, 0.12)
    # Section 3.1: a_max is smallest at k1 = 0.21 as k2 -> 0; j_max near (0.34, 0.07).
    assert abs(result.a_min[1] - 0.21) <= 0.01 and result.a_min[2] < 1e-3
    assert abs(result.j_min[1] - 0.34) <= 0.01 and abs(result.j_min[2] - 0.07) <= 0.02


def test_paper_cubic_agrees_with_optimizer_on_its_stated_domain():
    table = paper_table()
    assert (table.lambda_min, table.lambda_max) == (5.0, 42.0)
    lams = np.linspace(table.lambda_min, table.lambda_max, 8)
    for optimum in optimize_many(lams, 0.5, 0.5, progress=False):
        k1, k2 = table(optimum.lam)
        assert abs(k1 - optimum.k1) <= 0.01, optimum.lam
        assert abs(k2 - optimum.k2) <= 0.02, optimum.lam
        assert optimum.objective(k1, k2) >= 0.99 * optimum.F, optimum.lam


def test_paper_cubic_departs_beyond_its_domain():
    table = paper_table()
    optimum = optimize(50.0, 0.5, 0.5)
    k2_paper = float(np.polynomial.polynomial.polyval(50.0, table.g2))
    assert abs(k2_paper - optimum.k2) > 0.02
