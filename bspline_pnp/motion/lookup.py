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


r"""Look-up of the optimal time-ratio factors lambda -> (k1*, k2*), optimized offline.

Two kinds of table, each with the range of lambda it covers and the eta and weights it was
made for; outside that range, or at another eta, the look-up refuses rather than
extrapolates. A lambda within a relative 1e-9 of an end of the range counts as inside it.

- :class:`NodeTable` (format ``bspline_pnp.lut/2``, the default ``config/lut_default.yaml``):
  the optimum at nodes evenly spaced in :math:`x = \ln(1 + \lambda)` from lambda = 0 (a
  vertical move) up, interpolated linearly in x. Made by ``bspline-pnp lut``, which also
  records how much of the objective F the interpolation loses between the nodes.
- :class:`LookupTable` (format ``bspline_pnp.lut/1``): the cubic of the paper's Eq. 23,
  :math:`k_i^* = \sum_{j=0}^{3} g_{i,j} \lambda^j`; the paper's Table 2 is
  ``config/lut_paper.yaml`` (``table: paper``), with the domain over which it was found to
  agree with this package's own optimizer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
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
FORMAT_NODES = 'bspline_pnp.lut/2'
#: Tables are matched to a request's eta within this tolerance.
ETA_TOLERANCE = 1e-9
#: A lambda this close (relative) to an end of a table's domain is inside it: the end.
DOMAIN_TOLERANCE = 1e-9


def _inside(lam: float, low: float, high: float, source: str) -> float:
    """lambda, moved onto the domain's end if it misses it by rounding only.

    Raises:
        DomainError: lambda outside [low, high] by more than the tolerance.
    """
    if low <= lam <= high:
        return lam
    if abs(lam - low) <= DOMAIN_TOLERANCE * max(abs(low), 1.0):
        return low
    if abs(lam - high) <= DOMAIN_TOLERANCE * abs(high):
        return high
    raise DomainError(lam, low, high, source)


def covers(table: 'LookupTable | NodeTable', lam: float) -> bool:
    """Whether lambda lies in the table's domain (within the rounding tolerance)."""
    try:
        _inside(lam, table.lambda_min, table.lambda_max, table.source)
    except DomainError:
        return False
    return True


def _check_eta(eta: float | None, table) -> None:
    if eta is not None and abs(eta - table.eta) > ETA_TOLERANCE:
        raise InvalidRequestError(
            'eta', eta, f'{table.eta:g} (the eta of the look-up table {table.source})',
            'generate a table for this eta (bspline-pnp lut) or enable online optimization')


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
        _check_eta(eta, self)
        lam = _inside(lam, self.lambda_min, self.lambda_max, self.source)
        return _cubic(self.g1, lam), _cubic(self.g2, lam)

    @classmethod
    def from_dict(cls, data: dict, source: str) -> 'LookupTable':
        """Validate the content of a table file."""
        _check_format(data, source, FORMAT)

        def number(key, low=-math.inf, high=math.inf, open_ends=False):
            return _number(data, source, key, low, high, open_ends)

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


def _check_format(data: Any, source: str, wanted: str) -> None:
    if not isinstance(data, dict):
        raise ConfigurationError(source, '<root>', type(data).__name__, 'a mapping')
    if data.get('format') != wanted:
        raise ConfigurationError(source, 'format', data.get('format'), repr(wanted))


def _number(data: dict, source: str, key: str, low: float = -math.inf, high: float = math.inf,
            open_ends: bool = False) -> float:
    value = data.get(key)
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)
    ok = ok and ((low < value < high) if open_ends else (low <= value <= high))
    if not ok:
        ends = '()' if open_ends else '[]'
        raise ConfigurationError(source, key, value,
                                 f'a number in {ends[0]}{low:g}, {high:g}{ends[1]}')
    return float(value)


@dataclass(frozen=True)
class NodeTable:
    """(k1*, k2*) at nodes evenly spaced in x = ln(1 + lambda) over [0, lambda_max].

    A look-up finds its interval from x directly and interpolates linearly in x: constant
    time, and never outside the range of the two nodes' values (F has kinks in lambda where
    its peaks change places, which a higher-order interpolant would overshoot).

    Attributes:
        k1: k1* at the nodes.
        k2: k2* at the nodes.
        lambda_max: Upper end of the domain (the lower end is 0).
        eta: Lift-off ratio the table was made for.
        w_a: Weight of the acceleration objective.
        source: Where the table comes from (file path or name).
        data: The whole file content, for reporting.
    """

    k1: tuple[float, ...]
    k2: tuple[float, ...]
    lambda_max: float
    eta: float
    w_a: float
    source: str
    data: Any = None
    lambda_min: float = 0.0
    x_scale: float = field(init=False, repr=False)

    def __call__(self, lam: float, eta: float | None = None) -> tuple[float, float]:
        """(k1*, k2*) for lambda, checking the domain and, if given, eta.

        Raises:
            DomainError: lambda outside [0, lambda_max].
            InvalidRequestError: lambda not finite, or eta differs from the table's.
        """
        lam = require_finite('lambda', lam)
        _check_eta(eta, self)
        lam = _inside(lam, 0.0, self.lambda_max, self.source)
        x = math.log1p(lam) * self.x_scale
        i = min(int(x), len(self.k1) - 2)
        t = x - i
        k1, k2 = self.k1, self.k2
        return k1[i] + t * (k1[i + 1] - k1[i]), k2[i] + t * (k2[i + 1] - k2[i])

    def __post_init__(self):
        """Cache the scale from x to node index."""
        object.__setattr__(self, 'x_scale', (len(self.k1) - 1) / math.log1p(self.lambda_max))

    @classmethod
    def from_dict(cls, data: dict, source: str) -> 'NodeTable':
        """Validate the content of a table file of format bspline_pnp.lut/2."""
        _check_format(data, source, FORMAT_NODES)
        eta = _number(data, source, 'eta', 0.0, 1.0, open_ends=True)
        w_a = _number(data, source, 'w_a', 0.0, 1.0, open_ends=True)
        if _number(data, source, 'lambda_min', 0.0, 0.0) != 0.0:
            raise ConfigurationError(source, 'lambda_min', data.get('lambda_min'), '0')
        high = _number(data, source, 'lambda_max', 0.0, open_ends=True)
        values = []
        for key in ('k1', 'k2'):
            value = data.get(key)
            if not (isinstance(value, list) and len(value) >= 2 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool)
                    and 0.0 < v < 1.0 for v in value)):
                raise ConfigurationError(source, key, _summary(value),
                                         'a list of two or more numbers in (0, 1)')
            values.append(tuple(float(v) for v in value))
        if len(values[0]) != len(values[1]):
            raise ConfigurationError(source, 'k2', f'{len(values[1])} values',
                                     f'as many as k1 ({len(values[0])})')
        return cls(values[0], values[1], high, eta, w_a, source, data)


def _summary(value: Any) -> Any:
    """Shorten a long list for an error message."""
    return f'a list of {len(value)}' if isinstance(value, list) and len(value) > 4 else value


def table_from_dict(data: Any, source: str) -> LookupTable | NodeTable:
    """Make a table of either format from the content of its file."""
    if isinstance(data, dict) and data.get('format') == FORMAT_NODES:
        return NodeTable.from_dict(data, source)
    return LookupTable.from_dict(data, source)


def write_table(data: dict, path: str) -> None:
    """Write the content of a table file (see optimizer.generate_*table) as YAML."""
    table_from_dict(data, path)
    kind = 'nodes in ln(1 + lambda)' if data['format'] == FORMAT_NODES else 'Eq. 23 cubic fit'
    header = (f'# Look-up table lambda -> (k1*, k2*) of bspline_pnp ({kind}).\n'
              f'# Made by: {data.get("made_by", {}).get("command", "")}\n')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(header)
        yaml.safe_dump(data, stream, sort_keys=False, default_flow_style=None, width=99)


def read_table(path: str) -> LookupTable | NodeTable:
    """Read and validate a table file (YAML) of either format."""
    return table_from_dict(read_yaml(path), path)


@functools.lru_cache(maxsize=1)
def paper_table() -> LookupTable:
    """Return the paper's Table 2 with its validated domain (config/lut_paper.yaml)."""
    return LookupTable.load(os.path.join(config_dir(), 'lut_paper.yaml'))


@functools.lru_cache(maxsize=1)
def default_table() -> NodeTable:
    """Return the default table: lambda from 0 to 1000 at eta = 0.5 (config/lut_default.yaml)."""
    return read_table(os.path.join(config_dir(), 'lut_default.yaml'))


def load_table(name_or_path: str | None) -> LookupTable | NodeTable:
    """Load 'default' (or None), 'paper', a file in config/ by name, or a file by path."""
    if name_or_path in (None, '', 'default'):
        return default_table()
    if name_or_path == 'paper':
        return paper_table()
    if os.path.sep not in name_or_path and not os.path.exists(name_or_path):
        candidate = os.path.join(config_dir(), name_or_path)
        if not candidate.endswith('.yaml'):
            candidate += '.yaml'
        return read_table(candidate)
    return read_table(name_or_path)
