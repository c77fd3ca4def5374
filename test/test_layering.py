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

"""The package is laid out as its architecture: each layer imports only what lies below it."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'bspline_pnp'
#: The subpackages, lowest first; ground modules (errors, parameters, data files) are in common.
LAYERS = ('common', 'motion', 'robots', 'simulation', 'ros', 'tools')
#: What each layer must never import (prefixes of module names).
FORBIDDEN = {
    'common': ('bspline_pnp.motion', 'bspline_pnp.robots', 'bspline_pnp.simulation',
               'bspline_pnp.ros', 'bspline_pnp.tools', 'numba', 'pinocchio'),
    'motion': ('bspline_pnp.robots', 'bspline_pnp.simulation', 'bspline_pnp.ros',
               'bspline_pnp.tools', 'pinocchio'),
    'robots': ('bspline_pnp.simulation', 'bspline_pnp.ros', 'bspline_pnp.tools'),
    'simulation': ('bspline_pnp.ros', 'bspline_pnp.tools'),
    'ros': ('bspline_pnp.tools',),
    'tools': (),
}
ROS_PACKAGES = ('rclpy', 'rosidl_runtime_py', 'builtin_interfaces', 'rcl_interfaces')


def imported_modules(path):
    """Every module name a file imports, at any depth (functions included)."""
    tree = ast.parse(path.read_text(), str(path))
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise AssertionError(f'{path}: relative import; use absolute names')
            names.append(node.module)
            names += [f'{node.module}.{alias.name}' for alias in node.names]
    return names


def is_ros(name):
    top = name.split('.')[0]
    return top in ROS_PACKAGES or top.endswith(('_msgs', '_srvs'))


def violations(layer, names):
    bad = [n for n in names if n.startswith(FORBIDDEN[layer])
           or (n.split('.')[0] == 'bspline_pnp' and n.split('.')[1:2] and n.split('.')[1]
               not in LAYERS)]
    if layer in ('common', 'motion', 'robots', 'simulation'):
        bad += [n for n in names if is_ros(n)]
    return sorted(set(bad))


def test_only_layers_and_init_sit_in_the_package():
    assert sorted(p.name for p in PACKAGE.glob('*.py')) == ['__init__.py']
    folders = sorted(p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != '__pycache__')
    assert folders == sorted(LAYERS)
    for layer in LAYERS:
        assert (PACKAGE / layer / '__init__.py').is_file()


@pytest.mark.parametrize('layer', LAYERS)
def test_layer_imports_only_what_lies_below(layer):
    files = sorted((PACKAGE / layer).glob('*.py'))
    assert files
    found = {str(f.relative_to(ROOT)): violations(layer, imported_modules(f)) for f in files}
    assert {k: v for k, v in found.items() if v} == {}


def test_no_private_name_is_imported_across_modules():
    private = []
    for path in sorted(PACKAGE.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('bspline_pnp'):
                private += [f'{path.relative_to(ROOT)}: {node.module}.{a.name}'
                            for a in node.names if a.name.startswith('_')]
    assert private == []


def test_the_checks_catch_a_violation():
    # The rules above are only worth something if they can fail.
    assert violations('motion', ['bspline_pnp.robots.model', 'numpy']) == [
        'bspline_pnp.robots.model']
    assert violations('robots', ['rclpy.node', 'trajectory_msgs.msg']) == [
        'rclpy.node', 'trajectory_msgs.msg']
    assert violations('simulation', ['bspline_pnp.ros.conversions']) == [
        'bspline_pnp.ros.conversions']
    assert violations('ros', ['rclpy', 'bspline_pnp.simulation.closed_loop']) == []
    assert violations('motion', ['bspline_pnp.planner']) == ['bspline_pnp.planner']
