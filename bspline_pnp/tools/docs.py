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
    """Return every generated part by name."""
    from bspline_pnp.ros import planner_settings
    from bspline_pnp.simulation import settings
    return {'planner_parameters': parameter_table(planner_settings.PARAMETERS,
                                                  planner_settings.load_values()),
            'simulator_parameters': parameter_table(settings.PARAMETERS,
                                                    settings.load_values()),
            'cli': cli_reference(), 'reproduce': command_output('reproduce'),
            'vibration': command_output('vibration')}


def update(folder: str, check: bool = False) -> list:
    """Rewrite (or with ``check`` only compare) the generated parts of folder's *.md files.

    Returns:
        The parts that differed, as 'file: name'; an unknown part's name is reported too.
    """
    generated = parts()
    stale = []
    for path in sorted(pathlib.Path(folder).glob('*.md')):
        text = path.read_text(encoding='utf-8')

        def replace(match):
            name = match.group(1)
            if name not in generated:
                stale.append(f'{path}: {name} (no such part)')
                return match.group(0)
            if match.group(2) != generated[name]:
                stale.append(f'{path}: {name}')
            return BEGIN.format(name) + '\n' + generated[name] + END
        new = _PART.sub(replace, text)
        if not check and new != text:
            path.write_text(new, encoding='utf-8')
    return stale
