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

"""Node parameters as data: typed specifications and the ROS 2 parameter-file layout.

A node's parameters are a tuple of :class:`ParameterSpec` (type, default, unit, range,
description). :func:`read_parameter_file` reads a file in the layout that
``--params-file`` also reads::

    <node_name>:
      ros__parameters:
        name: value

and checks every value against its specification; an error names the file, the key,
the value and the allowed range.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Optional, Sequence

from bspline_pnp.common.errors import ConfigurationError
from bspline_pnp.common.yaml_files import read_yaml


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter of the planner node.

    Attributes:
        name: Parameter name.
        kind: 'string', 'double', 'integer' or 'double_array'.
        default: Default value.
        unit: SI unit, or '' for none.
        description: One line for ``ros2 param describe``.
        low: Lower bound (numbers).
        high: Upper bound (numbers).
        low_open: Whether the lower bound is excluded.
        high_open: Whether the upper bound is excluded.
        choices: Allowed strings, or None for any non-empty string.
        read_only: Whether it can change only at start-up.
    """

    name: str
    kind: str
    default: Any
    unit: str
    description: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    choices: Optional[tuple[str, ...]] = None
    read_only: bool = False
    high_open: bool = False

    @property
    def allowed(self) -> str:
        """The allowed values as text."""
        if self.kind == 'string':
            return f'one of {list(self.choices)}' if self.choices else 'a string'
        low = '(' if self.low_open else '['
        kind = 'list of doubles' if self.kind == 'double_array' else self.kind
        high = ')' if self.high_open else ']'
        return f'{kind} in {low}{self.low:g}, {self.high:g}{high}' + (
            f' [{self.unit}]' if self.unit else '')

    def check(self, value: Any, source: str) -> Any:
        """Return the value in its type, or raise ConfigurationError naming the range."""
        if self.kind == 'string':
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ConfigurationError(source, self.name, value, self.allowed)
            return value
        if self.kind == 'double_array':
            if not isinstance(value, (list, tuple)):
                raise ConfigurationError(source, self.name, value, self.allowed)
            return [self._number(item, value, source) for item in value]
        return self._number(value, value, source)

    def _number(self, value: Any, whole: Any, source: str) -> Any:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigurationError(source, self.name, whole, self.allowed)
        if self.kind == 'integer' and not float(value).is_integer():
            raise ConfigurationError(source, self.name, whole, self.allowed)
        number = float(value)
        inside = (number > self.low if self.low_open else number >= self.low) and (
            number < self.high if self.high_open else number <= self.high)
        if not (math.isfinite(number) and inside):
            raise ConfigurationError(source, self.name, whole, self.allowed)
        return int(number) if self.kind == 'integer' else number


def read_parameter_file(path: str, node_name: str, specs: Sequence[ParameterSpec]) -> dict:
    """Every parameter's value: the file's where it sets one, else the default.

    Raises:
        ConfigurationError: Unreadable or malformed YAML, a wrong layout, an unknown key,
            or a value out of range.
    """
    document = read_yaml(path)
    if not isinstance(document, dict) or len(document) != 1:
        raise ConfigurationError(path, '<root>', document,
                                 f'one mapping {node_name}: {{ros__parameters: {{...}}}}')
    (node, section), = document.items()
    if node not in (node_name, f'/{node_name}', '/**') or not isinstance(section, dict) or \
            set(section) != {'ros__parameters'}:
        raise ConfigurationError(path, str(node), section,
                                 f'{node_name} (or /**) with one key ros__parameters')
    given = section['ros__parameters'] or {}
    if not isinstance(given, dict):
        raise ConfigurationError(path, f'{node}.ros__parameters', given, 'a mapping')
    by_name = {spec.name: spec for spec in specs}
    values = {spec.name: spec.default for spec in specs}
    for key, value in given.items():
        if key not in by_name:
            raise ConfigurationError(path, key, value, f'a parameter of {sorted(by_name)}')
        values[key] = by_name[key].check(value, path)
    return values
