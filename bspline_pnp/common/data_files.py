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

"""Where the package's data files (config, urdf) are: source tree or install space.

In a development checkout (this package's sources next to ``package.xml`` and
``config/``) the files are read from the source tree, so an edit takes effect at once.
Installed (``colcon build``, ``pip install``), they are in ``share/bspline_pnp``, found
through the ament index (``AMENT_PREFIX_PATH``, set by sourcing the install space), then
under the running Python's prefix. ``$BSPLINE_PNP_CONFIG_DIR`` overrides the config folder.
"""

import os
import sys

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
from bspline_pnp.common.errors import ConfigurationError

PACKAGE = 'bspline_pnp'
#: A file every config folder of the package holds; it tells a real one from a stray folder.
MARKER = 'lut_paper.yaml'


def _source_tree() -> str:
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.dirname(os.path.dirname(here))


def _ament_share() -> str:
    """Return the package's share folder from the ament index, or '' where it is not indexed."""
    try:
        return get_package_share_directory(PACKAGE)
    except (PackageNotFoundError, OSError):  # not indexed, or AMENT_PREFIX_PATH unset
        return ''


def share_candidates() -> list[str]:
    """Folders that may hold ``config/`` and ``urdf/``, in the order they are tried."""
    source = _source_tree()
    candidates = []
    if os.path.isfile(os.path.join(source, 'package.xml')):
        candidates.append(source)
    candidates += [_ament_share(), os.path.join(sys.prefix, 'share', PACKAGE)]
    return [c for c in candidates if c]


def config_dir() -> str:
    """Folder of the package's configuration files (see the module docstring for the order).

    Raises:
        ConfigurationError: No candidate holds the package's configuration.
    """
    override = os.environ.get('BSPLINE_PNP_CONFIG_DIR', '')
    candidates = ([override] if override else []) + [
        os.path.join(c, 'config') for c in share_candidates()]
    for candidate in candidates:
        if os.path.isfile(os.path.join(candidate, MARKER)):
            return candidate
    raise ConfigurationError(MARKER, 'config directory', candidates,
                             'a folder holding the package configuration (source the install '
                             'space, or set BSPLINE_PNP_CONFIG_DIR)')
