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

"""Shared timing helper of the benchmarks."""

import argparse
import datetime
import hashlib
import os
import pathlib
import platform
import statistics
import subprocess
import time

import ruckig


def timed(function, repeats):
    """Return (median, p99) wall time of function() in seconds, after one warm-up call."""
    function()
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        function()
        times.append(time.perf_counter() - began)
    times.sort()
    return statistics.median(times), times[int(0.99 * (len(times) - 1))]


def timed_together(functions, repeats, block=10):
    """Return (median, p99) of each function, timed in turns of ``block`` calls each.

    After one warm-up call each: a, a, ..., b, b, ..., c, c, ..., then a again, until each
    ran ``repeats`` times. On a noisy machine a slow spell then falls on every function
    alike, so that their ratios hold where back-to-back series would not, while the calls
    within a turn keep their caches warm as a caller's loop would (one call each in turn
    would time a small function cold after a large one).
    """
    for function in functions:
        function()
    times = [[] for _ in functions]
    while len(times[0]) < repeats:
        for function, series in zip(functions, times):
            for _ in range(min(block, repeats - len(series))):
                began = time.perf_counter()
                function()
                series.append(time.perf_counter() - began)
    return [(statistics.median(series), sorted(series)[int(0.99 * (len(series) - 1))])
            for series in times]


def replace_between(path, text, begin, end, create=False) -> None:
    """Put text between the markers begin and end of a file (appended first if create)."""
    with open(path) as handle:
        content = handle.read()
    if begin not in content or end not in content:
        if not create:
            raise SystemExit(f'{path}: the markers {begin} / {end} are missing')
        content += f'\n{begin}\n{end}\n'
    head, rest = content.split(begin, 1)
    _, tail = rest.split(end, 1)
    with open(path, 'w') as handle:
        handle.write(f'{head}{begin}\n{text}\n{end}{tail}')


def arguments(doc: str, quick: str):
    """Parse the common options of a benchmark that writes its results: --quick, --no-write."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help=quick)
    parser.add_argument('--no-write', action='store_true', help='print only')
    return parser.parse_args()


def digest(script) -> str:
    """Return the first 12 hex digits of a script's SHA-256."""
    return hashlib.sha256(pathlib.Path(script).read_bytes()).hexdigest()[:12]


def stamp(root: str, script=None) -> str:
    """Name the commit, the date and the machine of a run, for generated documents.

    With ``script`` (a path), also the script and its digest: test/test_docs.py fails once
    the script changed and what it generated was not generated again.
    """
    text = (f'commit {commit(root)}, {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d}, '
            f'{machine()}')
    if script is not None:
        name = pathlib.Path(script).relative_to(root).as_posix()
        text += f', {name} sha256={digest(script)}'
    return text


def machine() -> str:
    """One line naming the CPU, the core count and the software."""
    model = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as handle:
            model = next(line.split(':', 1)[1].strip() for line in handle
                         if line.startswith('model name'))
    except (OSError, StopIteration):
        pass
    return (f'{model}, {os.cpu_count()} cores, Python {platform.python_version()}, '
            f'ruckig {ruckig.__version__ if hasattr(ruckig, "__version__") else "0.19.4"}, '
            f'toppra 0.6.10')


def commit(root: str) -> str:
    """Name the commit of the working tree, marked when it has uncommitted changes."""
    def git(*args):
        return subprocess.run(['git', *args], cwd=root, capture_output=True, text=True,
                              check=False).stdout.strip()
    head = git('rev-parse', '--short', 'HEAD') or 'unknown'
    return head + (' (with uncommitted changes)' if git('status', '--porcelain', '--',
                                                        'bspline_pnp', 'bench') else '')
