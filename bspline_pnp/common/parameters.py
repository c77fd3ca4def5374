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
import re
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


#: Parameters every rclpy node has besides its own: a file may set them for rclpy (through
#: ``--params-file``); reading a node's own file, they are left to rclpy.
STANDARD_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def read_parameter_file(path: str, node_name: str, specs: Sequence[ParameterSpec],
                        namespace: str = '/', others: Sequence[str] = ()) -> dict:
    """Every parameter's value: the file's where it sets one, else the default.

    The file is in the layout of ``--params-file``: sections keyed by node name (``name``,
    ``/ns/name``, nested namespace mappings, or patterns with ``*`` and ``**`` such as
    ``/**``), each with ``ros__parameters``. The sections that match the node
    (``namespace`` + ``node_name``) apply, the patterns first, then the plain name, then
    the fully qualified one, each later one overriding; the other nodes' sections are left
    to them. In a pattern's section, a parameter of another of the package's nodes
    (``others``) is left to that node; any other unknown key is refused.

    Raises:
        ConfigurationError: Unreadable or malformed YAML, a wrong layout, no section for
            this node, an unknown key, or a value out of range (one line: file, key,
            reason).
    """
    document = read_yaml(path)
    sections = _sections(document, path, '')
    qualified = namespace.rstrip('/') + '/' + node_name
    matching = sorted((section for section in sections
                       if _specificity(section[0], qualified, node_name) is not None),
                      key=lambda section: _specificity(section[0], qualified, node_name))
    if not matching:
        raise ConfigurationError(path, '<node sections>', [name for name, _ in sections],
                                 f'a section for {qualified}: {node_name}, {qualified}, /** '
                                 'or a pattern matching it')
    by_name = {spec.name: spec for spec in specs}
    values = {spec.name: spec.default for spec in specs}
    for section, given in matching:
        shared = '*' in section
        for key, value in given.items():
            if key in STANDARD_PARAMETERS or key.startswith('qos_overrides.'):
                continue
            if key not in by_name:
                if shared and key in others:
                    continue
                raise ConfigurationError(path, f'{section}.ros__parameters.{key}', value,
                                         f'a parameter of {node_name}: {sorted(by_name)}')
            values[key] = by_name[key].check(value, path)
    return values


def _sections(document, path: str, prefix: str) -> list:
    """List (node name or pattern, flat parameters) of a parameter file, in file order."""
    if not isinstance(document, dict) or not document:
        raise ConfigurationError(path, prefix or '<root>', document,
                                 'a mapping of node names to {ros__parameters: {...}}')
    out = []
    for key, value in document.items():
        text = str(key)
        name = f'{prefix}/{text.strip("/")}' if prefix else text.rstrip('/') or '/'
        if isinstance(value, dict) and 'ros__parameters' in value:
            if set(value) != {'ros__parameters'}:
                extra = sorted(str(k) for k in value if k != 'ros__parameters')
                raise ConfigurationError(path, f'{name}.{extra[0]}', value[extra[0]],
                                         'only ros__parameters under a node name')
            given = value['ros__parameters'] or {}
            if not isinstance(given, dict):
                raise ConfigurationError(path, f'{name}.ros__parameters', given, 'a mapping')
            out.append((name, _flat(given, '')))
        else:  # a namespace: the names under it are fully qualified
            out.extend(_sections(value, path, '/' + name.strip('/')))
    return out


def _flat(given: dict, prefix: str) -> dict:
    """Flatten nested parameter mappings into dotted names, as ROS does."""
    out = {}
    for key, value in given.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(_flat(value, name + '.'))
        else:
            out[name] = value
    return out


def _specificity(section: str, qualified: str, node_name: str) -> Optional[int]:
    """Rank of a section that applies to the node (None: another node's)."""
    if section == qualified:
        return 2
    if section == node_name:  # a plain name: the node in any namespace
        return 1
    if '*' in section and re.fullmatch(_pattern(section), qualified):
        return 0
    return None


def _pattern(section: str) -> str:
    """Return the regular expression of a node-name pattern (``*`` one name, ``**`` any)."""
    parts = []
    for token in section.strip('/').split('/'):
        if token == '**':
            parts.append('(?:/[^/]+)*')
        else:
            parts.append('/' + '[^/]+'.join(re.escape(piece) for piece in token.split('*')))
    return ''.join(parts)
