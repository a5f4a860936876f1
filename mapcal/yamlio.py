"""The one YAML parser mapcal reads every file with (map, layout, labels, parameters, ground truth).

:class:`YamlLoader` is PyYAML's ``SafeLoader`` (no Python objects are ever
constructed); :func:`parse_yaml` parses a document with it. Every YAML
rule mapcal applies on reading lives here, in one place.
"""

from __future__ import annotations

from typing import Any

import yaml


class YamlLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader, the base of every YAML read in mapcal."""


def parse_yaml(text: str) -> Any:
    """Parse one YAML document with :class:`YamlLoader` (safe: plain data only).

    Raises ``yaml.YAMLError`` for malformed text (callers turn it into an
    :class:`~mapcal.errors.InputError` naming the file).
    """
    return yaml.load(text, Loader=YamlLoader)


def sequence_item_lines(text: str, key: str) -> list[int]:
    """1-based line of each item of the top-level sequence ``key`` in a YAML document.

    For messages that point at an entry (``layout.yaml line 14: labels[3] ...``).
    Returns an empty list when the text has no such sequence (or is not YAML).

    Examples
    --------
    >>> sequence_item_lines("a: 1\\nlabels:\\n  - {id: A}\\n  - {id: B}\\n", "labels")
    [3, 4]
    """
    try:
        root = yaml.compose(text, Loader=YamlLoader)
    except yaml.YAMLError:
        return []
    if not isinstance(root, yaml.MappingNode):
        return []
    for key_node, value_node in root.value:
        if isinstance(key_node, yaml.ScalarNode) and key_node.value == key \
                and isinstance(value_node, yaml.SequenceNode):
            return [item.start_mark.line + 1 for item in value_node.value]
    return []
