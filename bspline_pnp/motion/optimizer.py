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


r"""Offline optimization of the time-ratio factors (the paper, Eqs. 20-23).

For a path shape (lambda, eta) the factors (k1, k2) maximize

.. math::
    F = w_a \frac{\min a_{max}}{a_{max}(k_1, k_2)}
        + w_j \frac{\min j_{max}}{j_{max}(k_1, k_2)}

over 0 < k1, k2 < 1 (Eqs. 20-22), with the two minima taken over the same domain.
The infimum of a_max lies on the edge k2 -> 0, so the domain is closed at
[K_MIN, 1 - K_MIN]. Each of the three problems starts from the best point of a
grid and is refined by bounded Nelder-Mead. Eq. 23 then fits k1* and k2* against
lambda with cubics, which :mod:`bspline_pnp.motion.lookup` stores as a table.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import datetime
import os
import time
from typing import Sequence

from bspline_pnp.common.errors import InvalidRequestError, require_finite, require_open_unit
from bspline_pnp.motion.bspline_profile import BSplineProfile
from bspline_pnp.motion.indices import compute_indices, Indices
from bspline_pnp.motion.path import U_VIA
import numpy as np
from scipy.optimize import minimize


K_MIN = 1e-4
GRID = 21
#: Local optima of the grid that each optimization refines.
STARTS = 3


def shape_profile(k1: float, k2: float, lam: float, eta: float) -> BSplineProfile:
    """Profile of the symmetric path with b = 1 and h = 1 / lambda (h = 1 if lambda = 0)."""
    height = 1.0 / lam if lam > 0.0 else 1.0
    v_via = height * np.array([0.0, eta, 1.0, eta, 0.0])
    return BSplineProfile._build(k1, k2, np.stack([U_VIA, v_via], axis=1))


def shape_scale(lam: float) -> tuple[float, float]:
    """Return the normalizing scale of (s_u, v): b = 1, or h = 1 for a vertical move."""
    return (1.0, 1.0) if lam > 0.0 else (0.0, 1.0)


def peak_indices(k: np.ndarray, lam: float, eta: float) -> tuple[float, float]:
    """(a_max, j_max) of the normalized path at k = (k1, k2)."""
    profile = shape_profile(float(k[0]), float(k[1]), lam, eta)
    a_max, j_max = profile.peaks(shape_scale(lam), (2, 3))
    return float(a_max), float(j_max)


@dataclass(frozen=True)
class Optimum:
    """Result of the optimization for one path shape.

    Attributes:
        lam: Width/height ratio.
        eta: Lift-off ratio.
        w_a: Weight of the acceleration objective (w_j = 1 - w_a).
        k1: Optimal k1*.
        k2: Optimal k2*.
        F: Objective of Eq. 22 at the optimum.
        a_min: min over k of a_max, and where: (value, k1, k2).
        j_min: min over k of j_max, and where: (value, k1, k2).
        indices: Indices of Eqs. 18-19 at the optimum.
    """

    lam: float
    eta: float
    w_a: float
    k1: float
    k2: float
    F: float
    a_min: tuple[float, float, float]
    j_min: tuple[float, float, float]
    indices: Indices

    def objective(self, k1: float, k2: float) -> float:
        """F of Eq. 22 at any (k1, k2) for this shape and weights."""
        a_max, j_max = peak_indices(np.array([k1, k2]), self.lam, self.eta)
        return self.w_a * self.a_min[0] / a_max + (1.0 - self.w_a) * self.j_min[0] / j_max


def _refine(function, start: np.ndarray) -> tuple[float, np.ndarray]:
    result = minimize(function, start, method='Nelder-Mead',
                      bounds=[(K_MIN, 1.0 - K_MIN)] * 2,
                      options={'xatol': 1e-7, 'fatol': 1e-11, 'maxiter': 800})
    return float(result.fun), np.asarray(result.x)


def _grid_minima(values: np.ndarray, nodes: np.ndarray) -> list[np.ndarray]:
    """Return the STARTS lowest local minima of a grid of values (8 neighbours), as k."""
    padded = np.pad(values, 1, constant_values=np.inf)
    rows, cols = values.shape
    lowest = np.ones(values.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                lowest &= values <= padded[1 + di:1 + di + rows, 1 + dj:1 + dj + cols]
    order = sorted(zip(values[lowest], *np.nonzero(lowest)))[:STARTS]
    return [np.array([nodes[i], nodes[j]]) for _, i, j in order]


def _minimize(function, values: np.ndarray, nodes: np.ndarray,
              starts: Sequence[Sequence[float]] = ()) -> tuple[float, np.ndarray]:
    """Refine from the grid's best local minima and from starts; keep the lowest result.

    The peaks make F a ridge that is narrow in k1 (lambda = 1.125: 0.004 wide, a tenth of
    the grid step), so the grid can miss the basin of the optimum: there Nelder-Mead from
    the grid reaches F = 0.8397, from the neighbouring lambda's optimum F = 0.8449. A table
    is therefore made with each node also started from its neighbours' optima.
    """
    candidates = _grid_minima(values, nodes) + [
        np.clip(np.asarray(k, dtype=float), K_MIN, 1.0 - K_MIN) for k in starts]
    return min((_refine(function, start) for start in candidates),
               key=lambda result: result[0])


def optimize(lam: float, eta: float = 0.5, w_a: float = 0.5,
             starts: Sequence[Sequence[float]] = ()) -> Optimum:
    """Optimal (k1*, k2*) of Eq. 22 for the shape (lambda, eta) and weights (w_a, 1 - w_a).

    Args:
        lam: Width/height ratio, >= 0 (0 for a vertical move).
        eta: Lift-off ratio, in (0, 1).
        w_a: Weight of F_a, in (0, 1); w_j = 1 - w_a.
        starts: More (k1, k2) to refine F from, beside the grid's best local optima (a
            neighbouring shape's optimum, say).

    Raises:
        InvalidRequestError: A value out of range.
    """
    lam = require_finite('lambda', lam)
    if lam < 0.0:
        raise InvalidRequestError('lambda', lam, '[0, inf)')
    eta = require_open_unit('eta', eta)
    w_a = require_open_unit('w_a', w_a)
    nodes = np.linspace(0.02, 0.98, GRID)
    grid = np.array([[peak_indices(np.array([a, b]), lam, eta) for b in nodes] for a in nodes])

    a_val, a_at = _minimize(lambda k: peak_indices(k, lam, eta)[0], grid[..., 0], nodes)
    j_val, j_at = _minimize(lambda k: peak_indices(k, lam, eta)[1], grid[..., 1], nodes)

    def negative_f(k):
        a_max, j_max = peak_indices(k, lam, eta)
        return -(w_a * a_val / a_max + (1.0 - w_a) * j_val / j_max)

    f_grid = w_a * a_val / grid[..., 0] + (1.0 - w_a) * j_val / grid[..., 1]
    f_val, k_at = _minimize(negative_f, -f_grid, nodes, starts)
    profile = shape_profile(float(k_at[0]), float(k_at[1]), lam, eta)
    indices = compute_indices(profile, *shape_scale(lam))
    return Optimum(lam, eta, w_a, float(k_at[0]), float(k_at[1]), -f_val,
                   (a_val, float(a_at[0]), float(a_at[1])),
                   (j_val, float(j_at[0]), float(j_at[1])), indices)


def _optimize_star(args: tuple) -> Optimum:
    return optimize(*args)


def optimize_many(lams: np.ndarray, eta: float, w_a: float, workers: int | None = None,
                  progress: bool = True, starts: Sequence[Sequence] | None = None,
                  desc: str = 'optimizing k1, k2') -> list[Optimum]:
    """Optimize every lambda in lams, in parallel processes, with a progress bar.

    starts, if given, holds for each lambda the extra starts of ``optimize``.
    """
    jobs = [(float(lam), eta, w_a, tuple(starts[i]) if starts is not None else ())
            for i, lam in enumerate(lams)]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), desc=desc, unit='lambda')
    results = []
    if workers <= 1:
        for job in jobs:
            results.append(_optimize_star(job))
            if bar:
                bar.update()
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for result in pool.map(_optimize_star, jobs):
                results.append(result)
                if bar:
                    bar.update()
    if bar:
        bar.close()
    return results


def fit_table(optima: list[Optimum], command: str, seconds: float) -> dict:
    """Cubic fit of Eq. 23 over the optima, as the content of a look-up table file."""
    lams = np.array([o.lam for o in optima])
    k1 = np.array([o.k1 for o in optima])
    k2 = np.array([o.k2 for o in optima])
    g1 = np.polynomial.polynomial.polyfit(lams, k1, 3)
    g2 = np.polynomial.polynomial.polyfit(lams, k2, 3)
    r1 = np.polynomial.polynomial.polyval(lams, g1) - k1
    r2 = np.polynomial.polynomial.polyval(lams, g2) - k2
    return {
        'format': 'bspline_pnp.lut/1',
        'source': 'generated',
        'eta': optima[0].eta,
        'w_a': optima[0].w_a,
        'w_j': 1.0 - optima[0].w_a,
        'lambda_min': float(lams.min()),
        'lambda_max': float(lams.max()),
        'g1': [float(x) for x in g1],
        'g2': [float(x) for x in g2],
        'fit_residuals': {
            'k1_max_abs': float(np.max(np.abs(r1))), 'k1_rms': float(np.sqrt(np.mean(r1 ** 2))),
            'k2_max_abs': float(np.max(np.abs(r2))), 'k2_rms': float(np.sqrt(np.mean(r2 ** 2))),
        },
        'samples': {
            'lambda': [float(x) for x in lams], 'k1': [float(x) for x in k1],
            'k2': [float(x) for x in k2], 'F': [float(o.F) for o in optima],
        },
        'made_by': {
            'command': command,
            'method': (f'per lambda: {GRID}x{GRID} grid over (k1, k2) then bounded Nelder-Mead '
                       f'from its {STARTS} best local optima for min a_max, min j_max and '
                       'max F (Eqs. 20-22); cubic least-squares fit of Eq. 23'),
            'date': datetime.date.today().isoformat(),
            'seconds': round(seconds, 2),
        },
    }


def generate_table(eta: float, w_a: float, lambda_min: float, lambda_max: float,
                   count: int = 50, workers: int | None = None, progress: bool = True,
                   command: str = '') -> dict:
    """Optimize on count evenly spaced lambdas and fit Eq. 23 (see fit_table)."""
    eta = require_open_unit('eta', eta)
    w_a = require_open_unit('w_a', w_a)
    lambda_min = require_finite('lambda_min', lambda_min)
    lambda_max = require_finite('lambda_max', lambda_max)
    if not 0.0 < lambda_min < lambda_max:
        raise InvalidRequestError('lambda_min, lambda_max', (lambda_min, lambda_max),
                                  '0 < lambda_min < lambda_max')
    if count < 4:
        raise InvalidRequestError('count', count, '[4, inf): a cubic needs four points')
    began = time.perf_counter()
    optima = optimize_many(np.linspace(lambda_min, lambda_max, count), eta, w_a, workers,
                           progress)
    return fit_table(optima, command, time.perf_counter() - began)


#: Largest lambda of a node table by default: a 2 m move at 2 mm clearance.
NODE_LAMBDA_MAX = 1000.0
#: Nodes of a node table by default (evenly spaced in ln(1 + lambda)).
NODE_COUNT = 240
#: Points checked per interval of a node table, between its nodes.
CHECKS_PER_INTERVAL = 3


def node_lambdas(lambda_max: float, count: int) -> np.ndarray:
    """Return count lambdas from 0 to lambda_max, evenly spaced in x = ln(1 + lambda)."""
    return np.expm1(np.linspace(0.0, np.log1p(lambda_max), count))


def _sweep_starts(optima: list[Optimum]) -> list[list[tuple[float, float]]]:
    """For each node, the optima of its two neighbours (continuation along lambda)."""
    ks = [(o.k1, o.k2) for o in optima]
    return [[ks[j] for j in (i - 1, i + 1) if 0 <= j < len(ks)] for i in range(len(ks))]


def generate_node_table(eta: float, w_a: float, lambda_max: float = NODE_LAMBDA_MAX,
                        count: int = NODE_COUNT, workers: int | None = None,
                        progress: bool = True, command: str = '',
                        checks: int = CHECKS_PER_INTERVAL, source: str = 'generated') -> dict:
    """Optimize (k1*, k2*) at nodes over lambda in [0, lambda_max], and check the look-up.

    The nodes are evenly spaced in x = ln(1 + lambda) (as dense in lambda near 0 as near 1,
    sparse where k* varies slowly). Each node is optimized from the grid, then again from
    its neighbours' optima until no node improves (the ridge of F can hide the optimum from
    the grid, see ``_minimize``). The look-up interpolates linearly in x; it is then checked
    against fresh optimizations at ``checks`` points inside every interval (never at a
    node), each started from the grid and from the interval's two nodes, by the loss of
    F = F(optimum) - F(looked-up k1, k2).

    Returns:
        The content of a table file of format ``bspline_pnp.lut/2``.
    """
    eta = require_open_unit('eta', eta)
    w_a = require_open_unit('w_a', w_a)
    lambda_max = require_finite('lambda_max', lambda_max)
    if not lambda_max > 0.0:
        raise InvalidRequestError('lambda_max', lambda_max, '(0, inf)')
    if count < 2:
        raise InvalidRequestError('count', count, '[2, inf): two nodes or more')
    if checks < 0:
        raise InvalidRequestError('checks', checks, '[0, inf)')
    began = time.perf_counter()
    lams = node_lambdas(lambda_max, count)
    optima = optimize_many(lams, eta, w_a, workers, progress, desc='nodes')
    for sweep in range(1, 4):
        again = optimize_many(lams, eta, w_a, workers, progress, _sweep_starts(optima),
                              desc=f'nodes from neighbours ({sweep})')
        better = [a.F > o.F + 1e-12 for a, o in zip(again, optima)]
        optima = [a if b else o for a, b, o in zip(again, better, optima)]
        if not any(better):
            break
    seconds_nodes = time.perf_counter() - began
    data = {
        'format': 'bspline_pnp.lut/2',
        'source': source,
        'eta': eta, 'w_a': w_a, 'w_j': 1.0 - w_a,
        'lambda_min': 0.0, 'lambda_max': lambda_max,
        'interpolation': 'linear in ln(1 + lambda), nodes evenly spaced in it',
        # 10 significant digits: rounding k by < 1e-10 is far below the look-up's own loss
        'k1': [_digits(o.k1) for o in optima],
        'k2': [_digits(o.k2) for o in optima],
        'F': [_digits(o.F) for o in optima],
    }
    data['check'] = check_node_table(data, checks, workers, progress)
    data['made_by'] = {
        'command': command,
        'method': (f'per node: {GRID}x{GRID} grid over (k1, k2), bounded Nelder-Mead from its '
                   f"{STARTS} best local optima and from the neighbouring nodes' optima, for "
                   'min a_max, min j_max and max F (Eqs. 20-22)'),
        'date': datetime.date.today().isoformat(),
        'seconds': round(time.perf_counter() - began, 1),
        'seconds_nodes': round(seconds_nodes, 1),
        'cores': workers or os.cpu_count() or 1,
    }
    return data


def _digits(value: float) -> float:
    return float(f'{value:.10g}')


def check_node_table(data: dict, checks: int = CHECKS_PER_INTERVAL, workers: int | None = None,
                     progress: bool = True) -> dict:
    """Loss of F of a node table's look-up against fresh optimizations between its nodes."""
    from bspline_pnp.motion.lookup import NodeTable
    table = NodeTable.from_dict(data, '<memory>')
    if checks == 0:
        return {'points': 0}
    x = np.linspace(0.0, np.log1p(table.lambda_max), len(table.k1))
    fractions = np.arange(1, checks + 1) / (checks + 1)
    xs = (x[:-1, None] + np.diff(x)[:, None] * fractions[None, :]).ravel()
    lams = np.expm1(xs)
    cell = np.repeat(np.arange(len(x) - 1), checks)
    starts = [[(table.k1[i], table.k2[i]), (table.k1[i + 1], table.k2[i + 1])] for i in cell]
    fresh = optimize_many(lams, table.eta, table.w_a, workers, progress, starts,
                          desc='checking the look-up')
    loss = np.array([o.F - o.objective(*table(o.lam)) for o in fresh])
    worst = int(np.argmax(loss))
    return {
        'points': int(loss.size), 'per_interval': checks,
        'loss_max': _digits(loss.max()), 'loss_max_at_lambda': _digits(lams[worst]),
        'loss_median': _digits(np.median(loss)), 'loss_min': _digits(loss.min()),
    }
