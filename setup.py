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

"""ament_python package set-up of bspline_pnp."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'bspline_pnp'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', [os.path.join('resource', PACKAGE)]),
        (os.path.join('share', PACKAGE), ['package.xml']),
        (os.path.join('share', PACKAGE, 'config'), glob('config/*.yaml')),
        (os.path.join('share', PACKAGE, 'urdf'), glob('urdf/*.urdf')),
        (os.path.join('share', PACKAGE, 'launch'), glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='bspline_pnp maintainers',
    maintainer_email='maintainers@bspline-pnp.invalid',
    description='Smooth pick-and-place trajectories with quintic B-splines for ROS 2.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'bspline-pnp = bspline_pnp.tools.cli:main',
            'planner_node = bspline_pnp.ros.entry:planner_node',
            'simulator_node = bspline_pnp.ros.entry:simulator_node',
            'recorder_node = bspline_pnp.ros.entry:recorder_node',
        ],
    },
)
