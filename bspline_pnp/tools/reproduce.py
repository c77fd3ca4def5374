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


"""Reproduction of the paper's published figures, side by side with ours.

Table 1 (normalized a_max, j_max of the three profiles on the EAC path), the optimum
k1*, k2* for the EAC, the three cycle times of Section 4 ([v] = 10 m/s,
[a] = 160 m/s^2, b = 0.7 m), and Table 2 (the paper's cubic against this package's
optimizer and against a cubic regenerated over the paper table's validated domain).
"""

from __future__ import annotations

from bspline_pnp.motion.lookup import paper_table
from bspline_pnp.motion.optimizer import optimize, optimize_many
from bspline_pnp.motion.planner import plan
from bspline_pnp.motion.timing import PAPER_LIMITS
import numpy as np


EAC = {'start': (0.0, 0.0, 0.0), 'goal': (0.7, 0.0, 0.0), 'height': 0.025, 'eta': 0.5}
PAPER_TABLE1 = {'lame': (7.8, 242.1), 'piecewise': (13.7, 132.5), 'bspline': (9.0, 84.0)}
PAPER_CYCLE = {'lame': 0.185, 'piecewise': 0.245, 'bspline': 0.198}
PAPER_K = (0.31, 0.12)
TABLE2_LAMBDAS = (5.0, 10.0, 15.0, 20.0, 25.0, 28.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0)


def _relative(ours: float, paper: float) -> float:
    return (ours - paper) / paper


def reproduce(print_table: bool = True, workers: int | None = None) -> dict:
    """Compute every reproduced figure; print the side-by-side tables if asked."""
    rows = {}
    for method in ('bspline', 'piecewise', 'lame'):
        k = PAPER_K if method == 'bspline' else None
        result = plan(EAC['start'], EAC['goal'], EAC['height'], PAPER_LIMITS, eta=EAC['eta'],
                      method=method, k=k)
        rows[method] = {'a_max': result.indices.a_max, 'j_max': result.indices.j_max,
                        'T': result.T, 'binding_limit': result.binding_limit,
                        'paper_a_max': PAPER_TABLE1[method][0],
                        'paper_j_max': PAPER_TABLE1[method][1], 'paper_T': PAPER_CYCLE[method]}
    optimum = optimize(28.0, 0.5, 0.5)
    table = paper_table()
    lams = np.array(TABLE2_LAMBDAS)
    optima = optimize_many(lams, 0.5, 0.5, workers=workers, progress=False)
    table2 = []
    for o in optima:
        k1p, k2p = (float(np.polynomial.polynomial.polyval(o.lam, g))
                    for g in (table.g1, table.g2))
        valid = 0.0 < k2p < 1.0 and 0.0 < k1p < 1.0
        table2.append({'lambda': o.lam, 'k1': o.k1, 'k2': o.k2, 'F': o.F,
                       'paper_k1': k1p, 'paper_k2': k2p,
                       'paper_F': o.objective(k1p, k2p) if valid else None,
                       'in_paper_domain': table.lambda_min <= o.lam <= table.lambda_max})
    domain = np.linspace(table.lambda_min, table.lambda_max, 12)
    refit = optimize_many(domain, 0.5, 0.5, workers=workers, progress=False)
    g1 = np.polynomial.polynomial.polyfit(domain, [o.k1 for o in refit], 3)
    g2 = np.polynomial.polynomial.polyfit(domain, [o.k2 for o in refit], 3)
    grid = np.linspace(table.lambda_min, table.lambda_max, 200)
    cubic_gap = {
        'k1_max_abs': float(np.max(np.abs(np.polynomial.polynomial.polyval(grid, g1)
                                          - np.polynomial.polynomial.polyval(grid, table.g1)))),
        'k2_max_abs': float(np.max(np.abs(np.polynomial.polynomial.polyval(grid, g2)
                                          - np.polynomial.polynomial.polyval(grid, table.g2)))),
    }
    result = {
        'table1': rows,
        'eac_optimum': {'k1': optimum.k1, 'k2': optimum.k2, 'F': optimum.F,
                        'F_at_paper_k': optimum.objective(*PAPER_K), 'paper_k1': PAPER_K[0],
                        'paper_k2': PAPER_K[1], 'a_max_min_at': list(optimum.a_min[1:]),
                        'j_max_min_at': list(optimum.j_min[1:])},
        'table2': table2,
        'refit': {'lambda_min': table.lambda_min, 'lambda_max': table.lambda_max,
                  'g1': [float(x) for x in g1], 'g2': [float(x) for x in g2],
                  'paper_g1': list(table.g1), 'paper_g2': list(table.g2),
                  'gap_to_paper_cubic': cubic_gap},
    }
    if print_table:
        print_reproduction(result)
    return result


def print_reproduction(result: dict) -> None:
    """Print the reproduction as plain-text tables."""
    print('Table 1 and cycle times (EAC: b = 0.7 m, h = 0.025 m, eta = 0.5, '
          '[v] = 10 m/s, [a] = 160 m/s^2)')
    print(f'{"profile":>10} {"a_max":>8} {"paper":>7} {"diff":>7} {"j_max":>8} {"paper":>7} '
          f'{"diff":>7} {"T [s]":>8} {"paper":>7} {"diff":>7}')
    for name, row in result['table1'].items():
        print(f'{name:>10} {row["a_max"]:8.2f} {row["paper_a_max"]:7.1f} '
              f'{_relative(row["a_max"], row["paper_a_max"]):+7.1%} {row["j_max"]:8.1f} '
              f'{row["paper_j_max"]:7.1f} {_relative(row["j_max"], row["paper_j_max"]):+7.1%} '
              f'{row["T"]:8.4f} {row["paper_T"]:7.3f} {_relative(row["T"], row["paper_T"]):+7.1%}')
    o = result['eac_optimum']
    print(f'\nEAC optimum (w_a = w_j = 0.5): k1* = {o["k1"]:.4f} (paper 0.31), '
          f'k2* = {o["k2"]:.4f} (paper 0.12); F = {o["F"]:.5f}, F at the paper\'s k = '
          f'{o["F_at_paper_k"]:.5f}')
    print(f'  a_max smallest at k1 = {o["a_max_min_at"][0]:.3f}, k2 = {o["a_max_min_at"][1]:.4f} '
          f'(paper 0.21, k2 -> 0); j_max smallest at k1 = {o["j_max_min_at"][0]:.3f}, '
          f'k2 = {o["j_max_min_at"][1]:.3f} (paper 0.34, 0.07)')
    print("\nTable 2: the paper's cubic against our optimizer")
    print(f'{"lambda":>7} {"k1*":>7} {"paper":>7} {"k2*":>7} {"paper":>7} {"F loss":>7} domain')
    for row in result['table2']:
        loss = ('   -   ' if row['paper_F'] is None
                else f'{(row["F"] - row["paper_F"]) / row["F"]:7.2%}')
        print(f'{row["lambda"]:7.1f} {row["k1"]:7.4f} {row["paper_k1"]:7.4f} {row["k2"]:7.4f} '
              f'{row["paper_k2"]:7.4f} {loss} {"yes" if row["in_paper_domain"] else "no"}')
    r = result['refit']
    print(f'\nCubic regenerated over [{r["lambda_min"]:g}, {r["lambda_max"]:g}]:')
    print('  g1 = ' + ', '.join(f'{x:.4g}' for x in r['g1']) + '   (paper '
          + ', '.join(f'{x:.4g}' for x in r['paper_g1']) + ')')
    print('  g2 = ' + ', '.join(f'{x:.4g}' for x in r['g2']) + '   (paper '
          + ', '.join(f'{x:.4g}' for x in r['paper_g2']) + ')')
    gap = r['gap_to_paper_cubic']
    print(f'  largest gap between the two cubics on the domain: k1 {gap["k1_max_abs"]:.4f}, '
          f'k2 {gap["k2_max_abs"]:.4f}')
