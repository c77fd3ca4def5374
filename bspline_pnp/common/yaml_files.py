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

"""Reading the package's YAML files: one reader, every failure a ConfigurationError.

A file that cannot be opened, is not UTF-8, is not YAML, or sets one key twice in a
mapping (which plain YAML loaders accept silently, keeping the last) is refused with
the file and the reason, so that no input can reach a caller as an untyped exception.
"""

from typing import Any

from bspline_pnp.common.errors import ConfigurationError
import yaml


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that refuses a key set twice in one mapping."""

    def construct_mapping(self, node, deep=False):
        """Build a mapping, refusing duplicate keys."""
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str) -> Any:
    """Return the document of a YAML file.

    Raises:
        ConfigurationError: The file is unreadable, not UTF-8, not YAML, or repeats a key.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            return yaml.load(stream, Loader=_UniqueKeyLoader)  # noqa: S506 - a safe loader
    except OSError as error:
        raise ConfigurationError(path, '<file>', path,
                                 f'a readable file ({error.strerror or error})') from None
    except UnicodeDecodeError as error:
        raise ConfigurationError(path, '<file>', f'byte {error.object[error.start]:#04x} at '
                                 f'offset {error.start}', 'a UTF-8 text file') from None
    except yaml.YAMLError as error:
        raise ConfigurationError(path, '<yaml>', ' '.join(str(error).split()),
                                 'valid YAML with unique keys') from None
