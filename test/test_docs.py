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

"""README and docs/: generated parts current, links inside the repository, commands run.

Every ``sh`` block of README.md and docs/*.md is run here as written, or its first line
names the test that runs it (``# tested by: test/FILE.py::NAME``), or it holds make targets.
"""

import os
import pathlib
import re
import subprocess
import sys

from bspline_pnp.tools.docs import update
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
LINK = re.compile(r'\]\(([^)#\s]+)')
BLOCK = re.compile(r'^```sh\n(.*?)^```', re.DOTALL | re.MULTILINE)


def test_the_generated_parts_are_what_the_code_gives():
    assert update(str(ROOT / 'docs'), check=True) == [], 'run: bspline-pnp docs'


def test_the_readme_is_short():
    assert len((ROOT / 'README.md').read_text().splitlines()) <= 200


@pytest.mark.parametrize('page', PAGES, ids=[p.name for p in PAGES])
def test_every_link_is_a_file_of_the_repository(page):
    text = page.read_text()
    for target in LINK.findall(text):
        if re.match(r'[a-z]+://', target):
            continue
        path = (page.parent / target).resolve()
        assert path.is_relative_to(ROOT) and path.exists(), f'{page.name}: {target}'
    assert '../shared' not in text and '/work/' not in text


FENCE = re.compile(r'^```(\S*)', re.MULTILINE)


def _blocks():
    return [block for page in PAGES for block in BLOCK.findall(page.read_text())]


@pytest.mark.parametrize('page', PAGES, ids=[p.name for p in PAGES])
def test_every_block_says_whether_it_holds_commands(page):
    # ```sh: commands, run here or named; ```text: output or a synopsis, not run
    openings = FENCE.findall(page.read_text())[::2]
    assert set(openings) <= {'sh', 'text', 'yaml'}, (page.name, openings)


def test_every_command_block_runs_or_names_what_runs_it():
    # A block is run here, or its first line names the test that runs it, or it holds
    # make targets (which CI runs: `make test`; `make demo` by hand).
    makefile = (ROOT / 'Makefile').read_text()
    run = []
    for block in _blocks():
        first = block.splitlines()[0]
        named = re.match(r'# tested by: (test/\w+\.py)::(\w+)', first)
        if named:
            source = (ROOT / named.group(1)).read_text()
            assert f'def {named.group(2)}(' in source, first
        elif first.startswith('# make targets'):
            for target in re.findall(r'^make (\S+)', block, re.MULTILINE):
                assert re.search(rf'^{re.escape(target)}:', makefile, re.MULTILINE), target
        else:
            run.append(block)
    assert run, 'the quick start is run here'


@pytest.mark.parametrize('index', range(len([b for b in _blocks() if not b.startswith('#')])))
def test_a_command_block_runs_as_written(index, tmp_path):
    block = [b for b in _blocks() if not b.startswith('#')][index]
    env = dict(os.environ, PATH=f'{pathlib.Path(sys.executable).parent}:{os.environ["PATH"]}')
    for line in block.splitlines():
        command = line.split('#', 1)[0].strip()
        if not command:
            continue
        done = subprocess.run(command, shell=True, cwd=tmp_path, env=env, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, (command, done.stdout[-2000:], done.stderr[-2000:])


def test_every_benchmark_part_was_measured_with_the_script_as_it_is():
    # docs/benchmarks.md holds what `make bench` printed (bench/record.py), each part with
    # its script's hash: a changed benchmark whose figures were not measured again fails.
    sys.path.insert(0, str(ROOT / 'bench'))
    try:
        from record import digest, PART
    finally:
        sys.path.pop(0)
    makefile = (ROOT / 'Makefile').read_text()
    benches = re.search(r'^BENCHES := (.*?)\n\n', makefile, re.MULTILINE | re.DOTALL).group(1)
    scripts = re.findall(r'bench/(\w+)\.py', benches)
    parts = dict(PART.findall((ROOT / 'docs' / 'benchmarks.md').read_text()))
    assert sorted(parts) == sorted(scripts)
    stale = [name for name in scripts if parts[name] != digest(ROOT / 'bench' / f'{name}.py')]
    assert not stale, f'run make bench: {stale} changed since their figures were measured'


def test_every_section_a_make_target_generates_was_generated_by_the_script_as_it_is():
    # `make peers` and `make settling` write sections of comparison.md, peers.md and
    # shaping.md, stamped with the script and its hash.
    sys.path.insert(0, str(ROOT / 'bench'))
    try:
        from benchtools import digest
    finally:
        sys.path.pop(0)
    found = 0
    for page in PAGES:
        for line in page.read_text().splitlines():
            if not line.startswith('Generated by `make '):
                continue
            stamp = re.search(r'(bench/\w+\.py) sha256=(\w+)', line)
            assert stamp, f'{page.name}: {line[:60]}... names no script'
            target = line.split('`')[1]
            assert digest(ROOT / stamp.group(1)) == stamp.group(2), f'run {target}'
            found += 1
    assert found >= 4  # comparison.md, peers.md (two sections), shaping.md
