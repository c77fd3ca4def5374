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

from bspline_pnp.common.errors import InvalidRequestError, require_finite, require_open_unit
from bspline_pnp.motion.bspline_profile import BSplineProfile
from bspline_pnp.motion.indices import compute_indices, Indices
from bspline_pnp.motion.path import U_VIA
import numpy as np
from scipy.optimize import minimize


K_MIN = 1e-4
GRID = 21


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


def optimize(lam: float, eta: float = 0.5, w_a: float = 0.5) -> Optimum:
    """Optimal (k1*, k2*) of Eq. 22 for the shape (lambda, eta) and weights (w_a, 1 - w_a).

    Args:
        lam: Width/height ratio, >= 0 (0 for a vertical move).
        eta: Lift-off ratio, in (0, 1).
        w_a: Weight of F_a, in (0, 1); w_j = 1 - w_a.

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

    def start_of(values):
        i, j = np.unravel_index(int(np.argmin(values)), values.shape)
        return np.array([nodes[i], nodes[j]])

    a_val, a_at = _refine(lambda k: peak_indices(k, lam, eta)[0], start_of(grid[..., 0]))
    j_val, j_at = _refine(lambda k: peak_indices(k, lam, eta)[1], start_of(grid[..., 1]))

    def negative_f(k):
        a_max, j_max = peak_indices(k, lam, eta)
        return -(w_a * a_val / a_max + (1.0 - w_a) * j_val / j_max)

    f_grid = w_a * a_val / grid[..., 0] + (1.0 - w_a) * j_val / grid[..., 1]
    f_val, k_at = _refine(negative_f, start_of(-f_grid))
    profile = shape_profile(float(k_at[0]), float(k_at[1]), lam, eta)
    indices = compute_indices(profile, *shape_scale(lam))
    return Optimum(lam, eta, w_a, float(k_at[0]), float(k_at[1]), -f_val,
                   (a_val, float(a_at[0]), float(a_at[1])),
                   (j_val, float(j_at[0]), float(j_at[1])), indices)


def _optimize_star(args: tuple[float, float, float]) -> Optimum:
    return optimize(*args)


def optimize_many(lams: np.ndarray, eta: float, w_a: float, workers: int | None = None,
                  progress: bool = True) -> list[Optimum]:
    """Optimize every lambda in lams, in parallel processes, with a progress bar."""
    jobs = [(float(lam), eta, w_a) for lam in lams]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), desc='optimizing k1, k2', unit='lambda')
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
                       'for min a_max, min j_max and max F (Eqs. 20-22); cubic least-squares '
                       'fit of Eq. 23'),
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
