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

"""Smooth pick-and-place trajectories with quintic B-splines (Li, Huang and Chetwynd 2018).

Layers, lowest first (each imports only those below it): ``common`` (errors, parameter
specifications, data files), ``motion`` (the paper's method), ``robots`` (models and joint
timing), ``simulation`` (closed loop), ``ros`` (nodes), ``tools`` (command line). Only ``ros``
and ``tools`` import ROS.
"""

__version__ = '0.1.0'
