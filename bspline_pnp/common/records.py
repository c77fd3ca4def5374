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

"""Makers of frozen dataclasses, for the records made on the planner's hot path.

The ``__init__`` that ``dataclass(frozen=True)`` writes sets each field through
``object.__setattr__``; for the plan's records that costs more than the rest of making
them. ``maker(cls)`` writes, once, a function that stores the fields into the new
instance's dictionary one by one instead: a ``Plan`` of 18 fields took 3.0 us by its
constructor and 0.7 us by its maker on this project's machine. A maker takes every field,
positionally, in declared order, and is for classes without ``__post_init__``; what it
makes compares equal to what the constructor makes (``test/test_records.py``).
"""

from __future__ import annotations

import dataclasses
from typing import Callable


def maker(cls: type) -> Callable:
    """Return a function of every field of the frozen dataclass ``cls`` that makes one.

    Raises:
        TypeError: ``cls`` is not a dataclass, has a ``__post_init__`` or a field that
            ``__init__`` does not take.
    """
    if hasattr(cls, '__post_init__') or any(not f.init for f in dataclasses.fields(cls)):
        raise TypeError(f'{cls.__name__} needs its constructor (__post_init__ or init=False)')
    names = [f.name for f in dataclasses.fields(cls)]
    arguments = ', '.join(names)
    lines = [f'def make_{cls.__name__}({arguments}):', '    instance = new(cls)',
             '    fields = instance.__dict__']
    lines += [f'    fields[{name!r}] = {name}' for name in names]
    lines.append('    return instance')
    namespace = {'new': object.__new__, 'cls': cls}
    exec('\n'.join(lines), namespace)  # our own source, from the field names
    function = namespace[f'make_{cls.__name__}']
    function.__doc__ = f'Return {cls.__name__}({arguments}) (see ``records.maker``).'
    return function


_FIELDS: dict = {}


def replaced(instance, **changes):
    """Return ``dataclasses.replace(instance, **changes)`` without running the constructor.

    For the classes a ``maker`` takes (no ``__post_init__``, every field in ``__init__``):
    the fields are copied from the instance's dictionary and the changed ones set, which
    is what the constructor would store (a cached property is not carried over). Raises
    TypeError for a name that is not a field.
    """
    cls = type(instance)
    names = _FIELDS.get(cls)
    if names is None:
        maker(cls)  # the same conditions
        names = _FIELDS[cls] = frozenset(f.name for f in dataclasses.fields(cls))
    unknown = [name for name in changes if name not in names]
    if unknown:
        raise TypeError(f'{cls.__name__} has no field {unknown[0]!r}')
    copy = object.__new__(cls)
    fields = copy.__dict__
    current = instance.__dict__
    for name in names:
        fields[name] = current[name]
    fields.update(changes)
    return copy
