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


"""Look-up tables: the default node table, the paper's, generated tables, their validation."""

import os

from bspline_pnp.common.errors import ConfigurationError, DomainError, InvalidRequestError
from bspline_pnp.motion.lookup import default_table, load_table, LookupTable, NodeTable, \
    paper_table, write_table
from bspline_pnp.motion.optimizer import generate_node_table, generate_table, optimize
import numpy as np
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


# --- the default table (issue 21): lambda from 0 to 1000, nodes in ln(1 + lambda) ---

def test_the_default_table_covers_vertical_to_a_2_m_move_at_2_mm():
    table = default_table()
    assert (table.lambda_min, table.lambda_max, table.eta, table.w_a) == (0.0, 1000.0, 0.5, 0.5)
    assert load_table(None) is table and load_table('default') is table
    check = table.data['check']
    # the generator's own measurement between the nodes, recorded in the file
    assert check['points'] >= 3 * (len(table.k1) - 1) and check['loss_max'] <= 0.002
    for lam in (0.0, 0.01, 1.0, 5.0, 28.0, 400.0, 1000.0):
        k1, k2 = table(lam, eta=0.5)
        assert 0.0 < k1 < 1.0 and 0.0 < k2 < 1.0


def _node_lambda(table, i):
    return float(np.expm1(i / table.x_scale))


@pytest.mark.parametrize('i', [0, 27, 120, 239])
def test_a_regenerated_node_matches_the_table(i):
    # An entry regenerated as the generator makes it (grid plus the neighbours' optima):
    # the same objective, and the table's k loses nothing of it. F is flat at its optimum
    # (loss ~ |dk|^2), so k itself is compared loosely and F tightly: Nelder-Mead stops at
    # fatol 1e-11 in F.
    table = default_table()
    lam = _node_lambda(table, i)
    starts = [(table.k1[j], table.k2[j]) for j in (i - 1, i + 1) if 0 <= j < len(table.k1)]
    fresh = optimize(lam, 0.5, 0.5, starts)
    assert fresh.F == pytest.approx(table.data['F'][i], abs=1e-6)
    assert fresh.F - fresh.objective(*table(lam)) < 1e-6
    assert abs(fresh.k1 - table.k1[i]) < 0.01 and abs(fresh.k2 - table.k2[i]) < 0.01


def test_between_nodes_the_look_up_loses_at_most_0_002_of_f():
    # Fresh optimizations at seeded random lambdas (never a node): the bound.
    table = default_table()
    rng = np.random.default_rng(21)
    for lam in np.expm1(rng.uniform(0.0, np.log1p(1000.0), 12)):
        x = np.log1p(lam) * table.x_scale
        i = min(int(x), len(table.k1) - 2)
        fresh = optimize(float(lam), 0.5, 0.5, [(table.k1[i], table.k2[i]),
                                                (table.k1[i + 1], table.k2[i + 1])])
        assert fresh.F - fresh.objective(*table(lam)) <= 0.002, lam


def test_the_look_up_is_linear_in_log1p_lambda_between_nodes():
    table = default_table()
    i = 57
    middle = float(np.expm1((i + 0.5) / table.x_scale))
    k1, k2 = table(middle)
    assert k1 == pytest.approx(0.5 * (table.k1[i] + table.k1[i + 1]), abs=1e-12)
    assert k2 == pytest.approx(0.5 * (table.k2[i] + table.k2[i + 1]), abs=1e-12)
    assert table(_node_lambda(table, i))[0] == pytest.approx(table.k1[i], abs=1e-12)


def test_no_refusal_by_rounding_at_either_end_of_a_domain():
    # 0.25 / 0.05 in floating point is 4.999999999999999: inside [5, 42], at its end.
    assert paper_table()(0.25 / 0.05) == paper_table()(5.0)
    assert paper_table()(42.0 * (1.0 + 5e-10)) == paper_table()(42.0)
    with pytest.raises(DomainError):
        paper_table()(5.0 * (1.0 - 2e-9))
    assert default_table()(1000.0 * (1.0 + 5e-10)) == default_table()(1000.0)
    assert default_table()(-1e-12) == default_table()(0.0)
    with pytest.raises(DomainError) as error:
        default_table()(1000.01)
    message = str(error.value)
    assert '1000.01' in message and '[0, 1000]' in message
    assert 'bspline-pnp lut --lambda-max' in message and "out_of_domain: 'optimize'" in message


def test_a_node_table_round_trips_and_records_its_check(tmp_path):
    data = generate_node_table(0.4, 0.6, lambda_max=10.0, count=5, workers=1, progress=False,
                               command='test', checks=1)
    path = tmp_path / 'nodes.yaml'
    write_table(data, str(path))
    table = load_table(str(path))
    assert isinstance(table, NodeTable) and table.lambda_max == 10.0 and len(table.k1) == 5
    assert table.data['check']['points'] == 4 and table.data['made_by']['command'] == 'test'
    assert table(10.0, eta=0.4) == pytest.approx((table.k1[-1], table.k2[-1]), abs=1e-12)
    with pytest.raises(InvalidRequestError, match='eta'):
        table(1.0, eta=0.5)


@pytest.mark.parametrize('change, key', [
    ({'format': 'bspline_pnp.lut/3'}, 'format'), ({'lambda_min': 1.0}, 'lambda_min'),
    ({'lambda_max': 0.0}, 'lambda_max'), ({'k1': [0.5]}, 'k1'), ({'k2': [0.5, 1.5]}, 'k2'),
    ({'k2': [0.1, 0.2, 0.3]}, 'k2'), ({'eta': True}, 'eta')])
def test_an_invalid_node_table_names_file_and_key(tmp_path, change, key):
    data = {'format': 'bspline_pnp.lut/2', 'eta': 0.5, 'w_a': 0.5, 'lambda_min': 0.0,
            'lambda_max': 10.0, 'k1': [0.5, 0.4], 'k2': [0.2, 0.1]}
    data.update(change)
    path = _write(tmp_path, yaml.safe_dump(data))
    with pytest.raises(ConfigurationError) as error:
        load_table(path)
    assert error.value.key == key and error.value.file == path
