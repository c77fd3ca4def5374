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

A file that cannot be opened, is not UTF-8, is not YAML, sets one key twice in a mapping
(which plain YAML loaders accept silently, keeping the last), or expands through aliases
to more than MAX_NODES values (a "YAML bomb": a few kB of nested aliases that stand for
10^9 strings) is refused with the file and the reason, so that no input can reach a
caller as an untyped exception or make it walk a billion values.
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


#: Most values (scalars, sequences, mappings) a file may stand for once its aliases are
#: expanded; the largest of the package's files (the default look-up table) has about 800.
MAX_NODES = 100_000


def _expanded_size(root: yaml.Node) -> int:
    """Count the values the node graph stands for, each alias counted in full.

    Every node is visited once (sizes of shared nodes are remembered), so the count is
    cheap even when it is astronomically large.
    """
    sizes: dict[int, int] = {}
    stack = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        if id(node) in sizes:
            continue
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [item for pair in node.value for item in pair]
        else:
            sizes[id(node)] = 1
            continue
        if children_done:
            sizes[id(node)] = 1 + sum(sizes.get(id(child), 0) for child in children)
        else:
            stack.append((node, True))
            stack.extend((child, False) for child in children if id(child) not in sizes)
    return sizes[id(root)]


def _load(stream) -> Any:
    loader = _UniqueKeyLoader(stream)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = _expanded_size(node)
        if size > MAX_NODES:
            raise _TooLarge(size)
        return loader.construct_document(node)
    finally:
        loader.dispose()


class _TooLarge(Exception):
    pass


def read_yaml(path: str) -> Any:
    """Return the document of a YAML file.

    Raises:
        ConfigurationError: The file is unreadable, not UTF-8, not YAML, repeats a key,
            nests too deeply, or expands to more than MAX_NODES values.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            return _load(stream)
    except OSError as error:
        raise ConfigurationError(path, '<file>', path,
                                 f'a readable file ({error.strerror or error})') from None
    except UnicodeDecodeError as error:
        raise ConfigurationError(path, '<file>', f'byte {error.object[error.start]:#04x} at '
                                 f'offset {error.start}', 'a UTF-8 text file') from None
    except yaml.YAMLError as error:
        raise ConfigurationError(path, '<yaml>', ' '.join(str(error).split())[:300],
                                 'valid YAML with unique keys') from None
    except _TooLarge as error:
        raise ConfigurationError(path, '<yaml>', f'{error.args[0]:.3g} values once its aliases '
                                 'are expanded', f'at most {MAX_NODES:,}') from None
    except RecursionError:
        raise ConfigurationError(path, '<yaml>', 'nesting deeper than Python can construct',
                                 'a configuration nested a few levels deep') from None
