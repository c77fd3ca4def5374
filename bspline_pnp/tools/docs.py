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

"""The generated parts of docs/: written from the code, so that they cannot drift from it.

A generated part sits between ``<!-- BEGIN GENERATED: name -->`` and ``<!-- END
GENERATED -->`` in a Markdown file; ``bspline-pnp docs`` rewrites every such part,
``bspline-pnp docs --check`` (run by the tests) names each one that differs from what the
code gives. Parts:

- ``planner_parameters``, ``simulator_parameters``: the nodes' parameters from their
  declared specifications (type, package default, range, unit, description, read-only).
- ``cli``: the ``--help`` of every ``bspline-pnp`` subcommand.
- ``reproduce``, ``vibration``: what ``bspline-pnp reproduce`` and ``bspline-pnp
  vibration`` print (the paper's tables side by side with ours; deterministic).
- ``everyday_delta``, ``everyday_scara``: the outcomes of 1,000 seeded everyday moves
  (``bspline_pnp.tools.everyday``).

A figure in the prose is quoted inline as ``<!-- value: group.key -->text<!-- /value -->``
(``bspline_pnp.tools.doc_values``). The README beside the folder is rewritten too.
"""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import re

BEGIN = '<!-- BEGIN GENERATED: {} -->'
END = '<!-- END GENERATED -->'
#: Width of the generated help text (argparse wraps to the terminal otherwise).
HELP_COLUMNS = 96
_PART = re.compile(r'<!-- BEGIN GENERATED: ([a-z_]+) -->\n(.*?)<!-- END GENERATED -->',
                   re.DOTALL)
_VALUE = re.compile(r'<!-- value: ([a-z_]+\.\w+) -->(.*?)<!-- /value -->')


def _default(spec, value) -> str:
    if spec.kind == 'string':
        return f'`{value}`' if value else '(empty)'
    if spec.kind == 'double_array':
        return '`[' + ', '.join(f'{v:g}' for v in value) + ']`' if value else '`[]`'
    return f'`{value:g}`' if isinstance(value, float) else f'`{value}`'


def parameter_table(specs, values: dict) -> str:
    """Return a Markdown table of parameters (defaults: the package's file)."""
    rows = ['| name | type | default | allowed | description |', '|---|---|---|---|---|']
    for spec in specs:
        allowed = spec.allowed.replace('|', '\\|')
        description = spec.description.replace('|', '\\|')
        if spec.read_only:
            description += ' (read-only)'
        kind = {'double_array': 'double[]'}.get(spec.kind, spec.kind)
        rows.append(f'| `{spec.name}` | {kind} | {_default(spec, values[spec.name])} | '
                    f'{allowed} | {description} |')
    return '\n'.join(rows) + '\n'


def cli_reference() -> str:
    """Return the ``--help`` of every subcommand, each in a block of its own."""
    from bspline_pnp.tools.cli import build_parser
    previous = os.environ.get('COLUMNS')
    os.environ['COLUMNS'] = str(HELP_COLUMNS)
    try:
        parser = build_parser()
        commands = parser._subparsers._group_actions[0].choices  # argparse keeps them here
        parts = []
        for name, command in commands.items():
            text = io.StringIO()
            with contextlib.redirect_stdout(text):
                command.print_help()
            parts.append(f'### `bspline-pnp {name}`\n\n```text\n{text.getvalue().rstrip()}\n'
                         '```\n')
        return '\n'.join(parts)
    finally:
        if previous is None:
            del os.environ['COLUMNS']
        else:
            os.environ['COLUMNS'] = previous


def command_output(*args: str) -> str:
    """Return what ``bspline-pnp ARGS`` prints, as a text block."""
    from bspline_pnp.tools.cli import main
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        status = main(list(args))
    if status:
        raise RuntimeError(f'bspline-pnp {" ".join(args)} exited with {status}')
    return f'```text\n{text.getvalue().rstrip()}\n```\n'


def parts() -> dict:
    """Return every generated part by name: a function that gives its text."""
    from bspline_pnp.ros import planner_settings
    from bspline_pnp.simulation import settings
    from bspline_pnp.tools.everyday import everyday_table
    return {'planner_parameters': lambda: parameter_table(planner_settings.PARAMETERS,
                                                          planner_settings.load_values()),
            'simulator_parameters': lambda: parameter_table(settings.PARAMETERS,
                                                            settings.load_values()),
            'cli': cli_reference, 'reproduce': lambda: command_output('reproduce'),
            'vibration': lambda: command_output('vibration'),
            'everyday_delta': lambda: everyday_table('delta'),
            'everyday_scara': lambda: everyday_table('scara')}


def pages(folder: str) -> list:
    """Return the folder's *.md files and the README.md beside it (if there is one)."""
    folder = pathlib.Path(folder)
    readme = folder.resolve().parent / 'README.md'
    return sorted(folder.glob('*.md')) + ([readme] if readme.exists() else [])


def update(folder: str, check: bool = False) -> list:
    """Rewrite (or with ``check`` only compare) the generated parts of folder's *.md files.

    Returns:
        The parts that differed, as 'file: name'; an unknown part's name is reported too.
    """
    from bspline_pnp.tools.doc_values import Values
    makers, made, values = parts(), {}, Values()
    stale = []
    for path in pages(folder):
        text = path.read_text(encoding='utf-8')

        def replace(match):
            name = match.group(1)
            if name not in makers:
                stale.append(f'{path}: {name} (no such part)')
                return match.group(0)
            if name not in made:
                made[name] = makers[name]()
            if match.group(2) != made[name]:
                stale.append(f'{path}: {name}')
            return BEGIN.format(name) + '\n' + made[name] + END

        def quote(match):
            value = values.get(match.group(1))
            if value is None:
                stale.append(f'{path}: {match.group(1)} (no such value)')
                return match.group(0)
            if match.group(2) != value:
                stale.append(f'{path}: {match.group(1)} ({match.group(2)!r} is now {value!r})')
            return f'<!-- value: {match.group(1)} -->{value}<!-- /value -->'
        new = _VALUE.sub(quote, _PART.sub(replace, text))
        if new.count('<!-- value:') != len(_VALUE.findall(new)):
            stale.append(f'{path}: a value quote that is not <!-- value: group.key -->'
                         'text<!-- /value --> on one line')
        if not check and new != text:
            path.write_text(new, encoding='utf-8')
    return stale
