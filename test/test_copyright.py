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


"""Every source file carries the Apache-2.0 license header (ament_copyright is not on PyPI)."""

import pathlib

import pytest


ROOT = pathlib.Path(__file__).resolve().parents[1]
FILES = sorted(p for folder in ('bspline_pnp', 'test', 'bench', 'launch') for p in
               (ROOT / folder).rglob('*.py')) + [ROOT / 'setup.py']


@pytest.mark.copyright
@pytest.mark.linter
@pytest.mark.parametrize('path', FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_license_header(path):
    head = path.read_text(encoding='utf-8')[:800]
    assert 'Copyright 2026 The bspline_pnp Authors' in head
    assert 'Licensed under the Apache License, Version 2.0' in head


def test_license_file_is_apache():
    assert 'Apache License' in (ROOT / 'LICENSE').read_text(encoding='utf-8')[:200]
