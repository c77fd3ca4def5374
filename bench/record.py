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

"""Run benchmarks, print what they print, and write it into docs/benchmarks.md.

Usage: ``python bench/record.py bench/bench_plan.py ...`` (``make bench``). Each script's
output goes between ``<!-- BEGIN BENCH: name sha256=H -->`` and ``<!-- END BENCH -->``,
under a line naming the commit, the date and the machine; H is the script's own hash, so
that a test (``test/test_docs.py``) fails once a script changed and its figures were not
measured again. A script that fails leaves its part as it was, and the exit status is 1.
"""

import os
import pathlib
import re
import subprocess
import sys

from benchtools import digest, stamp

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / 'docs' / 'benchmarks.md'
PART = re.compile(r'<!-- BEGIN BENCH: (\w+) sha256=(\w+) -->\n.*?<!-- END BENCH -->',
                  re.DOTALL)


def part(name: str, sha: str, output: str) -> str:
    """Return the text of one benchmark's part."""
    return (f'<!-- BEGIN BENCH: {name} sha256={sha} -->\n`bench/{name}.py`, '
            f'{stamp(str(ROOT))}:\n\n```text\n{output.rstrip()}\n```\n<!-- END BENCH -->')


def main(scripts) -> int:
    """Run each script, then rewrite its part of the page (appended if it has none)."""
    failed = []
    parts = {}
    for script in map(pathlib.Path, scripts):
        print(f'== {script}', flush=True)
        run = subprocess.run([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                             env=os.environ)
        sys.stdout.write(run.stdout)
        if run.returncode:
            failed.append(str(script))
            continue
        parts[script.stem] = part(script.stem, digest(script), run.stdout)
    text = PAGE.read_text(encoding='utf-8')
    found = set()

    def replace(match):
        found.add(match.group(1))
        return parts.get(match.group(1), match.group(0))
    text = PART.sub(replace, text)
    for name in parts.keys() - found:
        text = text.rstrip() + '\n\n' + parts[name] + '\n'
    PAGE.write_text(text, encoding='utf-8')
    print(f'wrote {len(parts)} parts of {PAGE.relative_to(ROOT)}', flush=True)
    if failed:
        print(f'failed: {", ".join(failed)}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
