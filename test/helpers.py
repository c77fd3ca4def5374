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
import subprocess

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
