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


"""The core imports no ROS package, and the package builds with colcon."""

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

from bspline_pnp.ros.client import pose_message
from nav_msgs.srv import GetPlan
import pytest
import rclpy


ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The layers that must run without ROS; every module of them is imported in the check.
CORE = ['bspline_pnp.' + '.'.join(p.relative_to(ROOT / 'bspline_pnp').with_suffix('').parts)
        for layer in ('common', 'motion', 'robots', 'simulation')
        for p in sorted((ROOT / 'bspline_pnp' / layer).glob('*.py'))]


def test_core_modules_import_no_ros():
    code = ('import sys\n'
            f'for name in {CORE!r}: __import__(name)\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in {"rclpy", "std_msgs", '
            '"geometry_msgs", "nav_msgs", "sensor_msgs", "trajectory_msgs", "diagnostic_msgs", '
            '"rosidl_runtime_py", "builtin_interfaces", "std_srvs", "rcl_interfaces"} '
            'or m.startswith(("bspline_pnp.ros", "bspline_pnp.tools")))\n'
            'print(",".join(bad))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert len(CORE) >= 25
    assert out.stdout.strip() == ''


@pytest.mark.ros
def test_colcon_build_installs_scripts_and_config(tmp_path):
    colcon = pathlib.Path(sys.executable).parent / 'colcon'
    workspace = tmp_path / 'ws'
    source = workspace / 'src' / 'bspline_pnp'
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', '__pycache__', '*.egg-info', '.hypothesis'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(pathlib.Path(sys.prefix)))
    env['PATH'] = f'{pathlib.Path(sys.executable).parent}:{env["PATH"]}'
    out = subprocess.run([str(colcon), 'build', '--packages-select', 'bspline_pnp'],
                         cwd=workspace, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    install = workspace / 'install' / 'bspline_pnp'
    for script in ('bspline-pnp', 'planner_node', 'simulator_node', 'recorder_node'):
        assert (install / 'lib' / 'bspline_pnp' / script).exists()
    launch = install / 'share' / 'bspline_pnp' / 'launch' / 'pick_place.launch.py'
    assert launch.exists()
    compile(launch.read_text(), str(launch), 'exec')
    assert (install / 'share' / 'bspline_pnp' / 'config' / 'lut_paper.yaml').exists()
    assert (install / 'share' / 'bspline_pnp' / 'package.xml').exists()
    for name in ('robot_delta.yaml', 'robot_scara.yaml'):
        assert (install / 'share' / 'bspline_pnp' / 'config' / name).exists()
    assert (install / 'share' / 'bspline_pnp' / 'urdf' / 'scara.urdf').exists()
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'bspline_pnp').exists()
    _run_from_the_install_space(workspace, tmp_path)


def _install_environment(workspace):
    """Return the environment after sourcing the install space (on top of the venv prefix)."""
    script = f'. {workspace / "install" / "setup.sh"} && env -0'
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    out = subprocess.run(['sh', '-c', script], env=env, capture_output=True, timeout=60,
                         cwd=workspace)
    assert out.returncode == 0, out.stderr
    pairs = [item.split('=', 1) for item in out.stdout.decode().split('\0') if '=' in item]
    return dict(pairs)


def _run_from_the_install_space(workspace, tmp_path):
    """Run the installed tool and planner node with nothing of the source tree in reach."""
    env = _install_environment(workspace)
    lib = workspace / 'install' / 'bspline_pnp' / 'lib' / 'bspline_pnp'
    elsewhere = tmp_path / 'elsewhere'
    elsewhere.mkdir()
    out = subprocess.run([str(lib / 'bspline-pnp'), 'plan', '--robot', 'delta', '--start',
                          '-0.35', '0', '-0.8', '--goal', '0.35', '0', '-0.8', '--height',
                          '0.025', '--json'], env=env, cwd=elsewhere, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)['binding_limit'] == 'arm_1.torque'
    code = ('import bspline_pnp.common.data_files as d, sys; '
            'print(d.__file__); print(d.config_dir())')
    where = subprocess.run([sys.executable, '-c', code], env=env, cwd=elsewhere,
                           capture_output=True, text=True, timeout=60).stdout.split()
    assert where[0].startswith(str(workspace / 'install')), where
    assert where[1] == str(workspace / 'install' / 'bspline_pnp' / 'share' / 'bspline_pnp'
                           / 'config')
    node = subprocess.Popen([str(lib / 'planner_node')], env=env, cwd=elsewhere,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        rclpy.init()
        client_node = rclpy.create_node('installed_planner_test')
        client = client_node.create_client(GetPlan, 'plan_pick_place')
        assert client.wait_for_service(timeout_sec=240.0)  # first start compiles the kernels
        future = client.call_async(GetPlan.Request(start=pose_message((-0.35, 0.0, -0.8)),
                                                   goal=pose_message((0.35, 0.0, -0.8))))
        deadline = time.monotonic() + 30.0
        while not future.done() and time.monotonic() < deadline:
            rclpy.spin_once(client_node, timeout_sec=0.05)
        assert future.done() and len(future.result().plan.poses) == 5
        client_node.destroy_node()
        rclpy.shutdown()
    finally:
        node.send_signal(signal.SIGINT)
        try:
            assert node.wait(timeout=30) == 0
        finally:
            try:
                os.killpg(node.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_launch_file_starts_installed_executables_with_their_configuration():
    import ast
    tree = ast.parse((ROOT / 'launch' / 'pick_place.launch.py').read_text())
    functions = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert functions == ['generate_launch_description']
    executables = [k.value.value for n in ast.walk(tree) if isinstance(n, ast.Call)
                   for k in n.keywords if k.arg == 'executable']
    setup = (ROOT / 'setup.py').read_text()
    assert executables and all(f"'{e} = bspline_pnp." in setup for e in executables)
    from bspline_pnp.ros.bringup import NODES
    assert sorted(executables) == sorted([*NODES, 'recorder_node'])
    assert 'config_file' in (ROOT / 'launch' / 'pick_place.launch.py').read_text()
    # Every parameter the launch file gives a node is one the node has (a mistyped one
    # would make it exit 1 on a full install, where launch is not run by these tests).
    from bspline_pnp.ros import planner_settings
    from bspline_pnp.simulation import settings as simulator_settings
    known = {'planner_node': set(planner_settings.SPECS) | {'config_file'},
             'simulator_node': set(simulator_settings.SPECS) | {'config_file'}}
    given = {}
    for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
        keywords = {k.arg: k.value for k in call.keywords}
        if 'executable' in keywords and 'parameters' in keywords:
            names = {key.value for d in keywords['parameters'].elts for key in d.keys}
            given[keywords['executable'].value] = names
    assert given['planner_node'] >= {'config_file', 'wait_for_subscribers'}
    for executable, names in given.items():
        assert names <= known[executable], (executable, names - known[executable])


#: rosdep keys of the Python modules the package imports; None: no rosdep key, documented
#: in package.xml with its pip install.
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'pinocchio': 'pinocchio', 'numba': 'python3-numba',
               'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
               'rosbags': None, 'mcap': None, 'ruckig': None, 'toppra': None}


def _imported_top_levels():
    import ast
    names = set()
    for path in list((ROOT / 'bspline_pnp').rglob('*.py')) + list((ROOT / 'launch').glob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - {'bspline_pnp', '__future__'}


def test_package_xml_declares_every_runtime_import():
    import xml.etree.ElementTree as ElementTree
    text = (ROOT / 'package.xml').read_text()
    root = ElementTree.fromstring(text)
    declared = {e.text for e in root.iter('exec_depend')}
    missing = []
    for name in sorted(_imported_top_levels()):
        key = ROSDEP_KEYS.get(name, name)  # ROS packages: the module is the package name
        if key is None:
            if f'pip install {name}' not in text and name not in text.split('<!--', 1)[-1]:
                missing.append(name)
        elif key not in declared:
            missing.append(f'{name} ({key})')
    assert missing == []
    assert {'rclpy', 'launch', 'launch_ros', 'ament_index_python', 'python3-numba'} <= declared


def test_launch_file_takes_a_namespace_and_the_trajectory_topic():
    import ast
    tree = ast.parse((ROOT / 'launch' / 'pick_place.launch.py').read_text())
    arguments = [n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
                 and getattr(n.func, 'id', '') == 'DeclareLaunchArgument']
    assert {'namespace', 'trajectory_topic', 'planner_config', 'simulator_config'} <= set(
        arguments)
    nodes = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and getattr(n.func, 'id', '') == 'Node']
    for node in nodes:
        assert 'namespace' in {k.arg for k in node.keywords}
