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


r"""Look-up of the optimal time-ratio factors lambda -> (k1*, k2*) (the paper, Eq. 23).

A table holds the cubic :math:`k_i^* = \sum_{j=0}^{3} g_{i,j} \lambda^j` and the range
of lambda it was fitted on, with the eta and weights it was made for. Outside that
range, or at another eta, the look-up refuses rather than extrapolates.

The default table is the paper's Table 2, with the domain over which it was found
to agree with this package's own optimizer (``config/lut_paper.yaml`` says how).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
import os
from typing import Any

from bspline_pnp.common.data_files import config_dir
from bspline_pnp.common.errors import ConfigurationError, DomainError, InvalidRequestError, \
    require_finite
from bspline_pnp.common.yaml_files import read_yaml
import numpy as np
import yaml


FORMAT = 'bspline_pnp.lut/1'
#: Tables are matched to a request's eta within this tolerance.
ETA_TOLERANCE = 1e-9


def _cubic(g: tuple[float, ...], lam: float) -> float:
    """g[0] + g[1] lam + g[2] lam^2 + g[3] lam^3 (Eq. 23), by Horner's rule."""
    return float(((g[3] * lam + g[2]) * lam + g[1]) * lam + g[0])


@dataclass(frozen=True)
class LookupTable:
    """Cubic fits of k1* and k2* against lambda over an explicit domain.

    Attributes:
        g1: Coefficients g_{1,0..3} of Eq. 23.
        g2: Coefficients g_{2,0..3} of Eq. 23.
        lambda_min: Lower end of the domain.
        lambda_max: Upper end of the domain.
        eta: Lift-off ratio the table was made for.
        w_a: Weight of the acceleration objective.
        source: Where the table comes from (file path or name).
        data: The whole file content, for reporting.
    """

    g1: tuple[float, ...]
    g2: tuple[float, ...]
    lambda_min: float
    lambda_max: float
    eta: float
    w_a: float
    source: str
    data: Any = None

    def __call__(self, lam: float, eta: float | None = None) -> tuple[float, float]:
        """(k1*, k2*) for lambda, checking the domain and, if given, eta.

        Raises:
            DomainError: lambda outside [lambda_min, lambda_max].
            InvalidRequestError: lambda not finite, or eta differs from the table's.
        """
        lam = require_finite('lambda', lam)
        if eta is not None and abs(eta - self.eta) > ETA_TOLERANCE:
            raise InvalidRequestError(
                'eta', eta, f'{self.eta:g} (the eta of the look-up table {self.source})',
                'generate a table for this eta (bspline-pnp lut) or enable online optimization')
        if not self.lambda_min <= lam <= self.lambda_max:
            raise DomainError(lam, self.lambda_min, self.lambda_max, self.source)
        return _cubic(self.g1, lam), _cubic(self.g2, lam)

    @classmethod
    def from_dict(cls, data: dict, source: str) -> 'LookupTable':
        """Validate the content of a table file."""
        if not isinstance(data, dict):
            raise ConfigurationError(source, '<root>', type(data).__name__, 'a mapping')
        if data.get('format') != FORMAT:
            raise ConfigurationError(source, 'format', data.get('format'), repr(FORMAT))

        def number(key, low=-math.inf, high=math.inf, open_ends=False):
            value = data.get(key)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) \
                and math.isfinite(value)
            ok = ok and ((low < value < high) if open_ends else (low <= value <= high))
            if not ok:
                ends = '()' if open_ends else '[]'
                raise ConfigurationError(source, key, value,
                                         f'a number in {ends[0]}{low:g}, {high:g}{ends[1]}')
            return float(value)

        def coefficients(key):
            value = data.get(key)
            if not (isinstance(value, list) and len(value) == 4 and all(
                    isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
                raise ConfigurationError(source, key, value, 'a list of 4 finite numbers')
            return tuple(float(v) for v in value)

        eta = number('eta', 0.0, 1.0, open_ends=True)
        w_a = number('w_a', 0.0, 1.0, open_ends=True)
        low = number('lambda_min', 0.0)
        high = number('lambda_max', low, open_ends=False)
        if not high > low:
            raise ConfigurationError(source, 'lambda_max', high,
                                     f'greater than lambda_min {low:g}')
        table = cls(coefficients('g1'), coefficients('g2'), low, high, eta, w_a, source, data)
        for lam in np.linspace(low, high, 201):
            k1, k2 = (float(np.dot(g, lam ** np.arange(4))) for g in (table.g1, table.g2))
            if not (0.0 < k1 < 1.0 and 0.0 < k2 < 1.0):
                raise ConfigurationError(
                    source, 'g1, g2', (round(k1, 4), round(k2, 4)),
                    f'k1, k2 in (0, 1) over the whole domain; fails at lambda = {lam:g}')
        return table

    @classmethod
    def load(cls, path: str) -> 'LookupTable':
        """Read and validate a table file (YAML)."""
        return cls.from_dict(read_yaml(path), path)


def write_table(data: dict, path: str) -> None:
    """Write the content of a table file (see optimizer.generate_table) as YAML."""
    LookupTable.from_dict(data, path)
    header = ('# Look-up table lambda -> (k1*, k2*) of bspline_pnp (Eq. 23 cubic fit).\n'
              f'# Made by: {data.get("made_by", {}).get("command", "")}\n')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(header)
        yaml.safe_dump(data, stream, sort_keys=False, default_flow_style=None, width=99)


@functools.lru_cache(maxsize=1)
def paper_table() -> LookupTable:
    """Return the paper's Table 2 with its validated domain (config/lut_paper.yaml)."""
    return LookupTable.load(os.path.join(config_dir(), 'lut_paper.yaml'))


def load_table(name_or_path: str | None) -> LookupTable:
    """Load the table 'paper' (or None), a file in config/ by name, or a file by path."""
    if name_or_path in (None, '', 'paper'):
        return paper_table()
    if os.path.sep not in name_or_path and not os.path.exists(name_or_path):
        candidate = os.path.join(config_dir(), name_or_path)
        if not candidate.endswith('.yaml'):
            candidate += '.yaml'
        return LookupTable.load(candidate)
    return LookupTable.load(name_or_path)
