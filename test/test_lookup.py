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


"""Look-up tables: the paper's default, generated tables and their validation."""

import os

from bspline_pnp.common.errors import ConfigurationError, DomainError, InvalidRequestError
from bspline_pnp.motion.lookup import load_table, LookupTable, paper_table, write_table
from bspline_pnp.motion.optimizer import generate_table, optimize
import pytest
import yaml


def test_paper_table_is_table2():
    table = paper_table()
    assert table.g1 == (0.579, -1.99e-2, 5.09e-4, -4.91e-6)
    assert table.g2 == (0.218, -1.09e-2, 4.15e-4, -5.41e-6)
    k1, k2 = table(28.0)
    assert k1 == pytest.approx(0.313, abs=1e-3) and k2 == pytest.approx(0.119, abs=1e-3)


@pytest.mark.parametrize('lam', [4.99, 42.01, 0.0, 100.0])
def test_outside_the_domain_is_an_error_stating_the_range(lam):
    with pytest.raises(DomainError) as error:
        paper_table()(lam)
    assert (error.value.lambda_min, error.value.lambda_max) == (5.0, 42.0)
    assert '[5, 42]' in str(error.value)


def test_other_eta_is_refused():
    with pytest.raises(InvalidRequestError, match='eta'):
        paper_table()(28.0, eta=0.4)


def test_generated_table_round_trip_and_matches_the_optimizer(tmp_path):
    data = generate_table(0.4, 0.6, 8.0, 20.0, count=6, workers=2, progress=False,
                          command='test')
    path = tmp_path / 'lut.yaml'
    write_table(data, str(path))
    table = load_table(str(path))
    assert (table.eta, table.w_a, table.lambda_min, table.lambda_max) == (0.4, 0.6, 8.0, 20.0)
    assert table.data['fit_residuals']['k1_max_abs'] < 0.01
    assert table.data['made_by']['command'] == 'test'
    optimum = optimize(14.0, 0.4, 0.6)
    k1, k2 = table(14.0, eta=0.4)
    assert abs(k1 - optimum.k1) < 0.01 and abs(k2 - optimum.k2) < 0.01


def _write(tmp_path, content):
    path = tmp_path / 'bad.yaml'
    path.write_text(content, encoding='utf-8')
    return str(path)


@pytest.mark.parametrize('change, key', [
    ({'format': 'other'}, 'format'), ({'eta': 1.5}, 'eta'), ({'lambda_min': -1.0}, 'lambda_min'),
    ({'lambda_max': 2.0}, 'lambda_max'), ({'g1': [1, 2]}, 'g1'),
    ({'lambda_max': 60.0}, 'g1, g2')])
def test_invalid_table_names_file_and_key(tmp_path, change, key):
    with open(os.path.join(os.path.dirname(paper_table().source), 'lut_paper.yaml')) as stream:
        data = yaml.safe_load(stream)
    data.update(change)
    path = _write(tmp_path, yaml.safe_dump(data))
    with pytest.raises(ConfigurationError) as error:
        LookupTable.load(path)
    assert error.value.key == key and error.value.file == path


def test_malformed_yaml_is_a_configuration_error(tmp_path):
    with pytest.raises(ConfigurationError, match='YAML'):
        LookupTable.load(_write(tmp_path, 'eta: [0.5\n'))
    with pytest.raises(ConfigurationError):
        LookupTable.load(str(tmp_path / 'missing.yaml'))
