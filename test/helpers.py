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


"""Helpers shared by the tests."""

import contextlib
import io
import json
import os
import subprocess
import sys
import textwrap

import numpy as np


def run_cli(*args):
    """Run ``bspline-pnp ARGS`` in this process; return it as a CompletedProcess.

    The command's exit status, standard output and standard error as a subprocess would
    give them (argparse's exit included), without an interpreter start per call.
    """
    from bspline_pnp.tools import cli
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as exit_:  # argparse refusing the arguments
            code = exit_.code if isinstance(exit_.code, int) else 2
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


_COMPILED_AGAIN = """
import importlib
import json
modules = [importlib.import_module(name) for name in {modules!r}]
{warm_up}
kernels = [k for module in modules for k in vars(module).values() if hasattr(k, 'signatures')]
before = [len(kernel.signatures) for kernel in kernels]
{request}
print(json.dumps([sum(before), [k.__name__ for k, b in zip(kernels, before)
                                 if len(k.signatures) != b]]))
"""


def compiled_again(modules, warm_up: str, request: str):
    """Run ``warm_up``, then ``request`` (code), in a fresh interpreter.

    Returns:
        How many signatures the kernels (numba dispatchers) of ``modules`` had after the
        warm-up, and the names of those that the request compiled again.
    """
    script = _COMPILED_AGAIN.format(modules=list(modules), warm_up=textwrap.dedent(warm_up),
                                    request=textwrap.dedent(request))
    run = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=600, check=True)
    count, names = json.loads(run.stdout.strip().splitlines()[-1])
    return count, names


def continuity_gaps(curve, max_order):
    """Relative jumps of derivatives 0..max_order at every interior break of a curve.

    Returns:
        Array (breaks - 2, max_order + 1): the largest jump over the axes, divided by the
        largest magnitude of that derivative on a 501-point grid.
    """
    tau = np.linspace(curve.breaks[0], curve.breaks[-1], 501)
    gaps = np.zeros((curve.coeffs.shape[0] - 1, max_order + 1))
    for order in range(max_order + 1):
        scale = np.max(np.abs(curve.evaluate(tau, order)))
        c = curve.derivative_coeffs(order)
        for span in range(c.shape[0] - 1):
            width = curve.breaks[span + 1] - curve.breaks[span]
            left = np.sum(c[span] * (width ** np.arange(c.shape[1]))[:, None], axis=0)
            gaps[span, order] = np.max(np.abs(left - c[span + 1][0])) / scale
    return gaps


# (axis, offset of the joint from the previous one [m]) of a 7-axis arm; the first six
# make a 6-axis arm with a non-spherical wrist (UR5-like proportions).
ARM_CHAIN = [('0 0 1', '0 0 0.10'), ('0 1 0', '0 0 0.10'), ('0 1 0', '0 0 0.40'),
             ('0 0 1', '0 0.05 0.20'), ('0 1 0', '0 0 0.20'), ('0 0 1', '0 0 0.10'),
             ('1 0 0', '0 0 0.08')]


def serial_arm(folder, joints: int):
    """Return a SerialRobot of the first ``joints`` joints of ARM_CHAIN (URDF in folder).

    Also used by ``bench/bench_robots.py`` for the 6-DOF arm beside the built-in robots.
    """
    from bspline_pnp.robots.model import JointLimit, JointLimits
    from bspline_pnp.robots.serial import SerialRobot
    links = ['<link name="base_link"/>']
    parent = 'base_link'
    for i, (axis, offset) in enumerate(ARM_CHAIN[:joints]):
        link = f'link_{i + 1}'
        links.append(
            f'<joint name="joint_{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{offset}"/><axis xyz="{axis}"/>'
            '<limit lower="-3" upper="3" velocity="5" effort="200"/></joint>'
            f'<link name="{link}"><inertial><origin xyz="0 0 0.05"/><mass value="1.5"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.004"/>'
            '</inertial></link>')
        parent = link
    links.append(f'<joint name="tool0_joint" type="fixed"><parent link="{parent}"/>'
                 '<child link="tool0"/><origin xyz="0 0 0.10"/></joint><link name="tool0"/>')
    path = os.path.join(str(folder), f'arm{joints}.urdf')
    with open(path, 'w') as handle:
        handle.write('<?xml version="1.0"?><robot name="arm">' + ''.join(links) + '</robot>')
    names = [f'joint_{i + 1}' for i in range(joints)]
    limits = JointLimits(tuple(JointLimit(n, (-3.0, 3.0), 5.0, 50.0, None, 200.0)
                               for n in names))
    home = np.array([0.0, 0.5, 1.0, 0.0, 0.8, 0.0, 0.3][:joints])
    return SerialRobot(f'arm{joints}', path, 'base_link', 'tool0', names, limits, 1e-4,
                       home=home)
