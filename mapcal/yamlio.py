"""The one YAML parser mapcal reads every file with (map, layout, labels, parameters, ground truth).

:class:`YamlLoader` is PyYAML's ``SafeLoader`` (no Python objects are ever
constructed); :func:`parse_yaml` parses a document with it. Every YAML
rule mapcal applies on reading lives here, in one place:

- alias budget: anchors and aliases (``&a`` / ``*a``) are allowed (ROS
  parameter files use them), but the nodes they stand for may add up to at
  most :data:`MAX_ALIAS_NODES` (a "billion laughs" document of a few hundred
  bytes would otherwise expand to gigabytes).
- text is Unicode text: a string holding a lone UTF-16 surrogate (written
  ``"\\uD800"`` in YAML) cannot be printed or written as UTF-8 and is refused.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

#: YAML 1.2 (core schema) floats that PyYAML's YAML 1.1 resolver leaves as strings: an
#: exponent without a dot or without a sign (``5e-2``, ``1e5``, ``1.0e3``) and a leading
#: dot with an exponent (``.5e3``). yaml-cpp (ROS 1 and Nav2) reads these as numbers.
YAML12_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+
                              |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?)$""", re.VERBOSE)


#: Most nodes all aliases of one document may stand for together.
MAX_ALIAS_NODES = 100_000


class AliasBudgetError(yaml.YAMLError):
    """A document's aliases expand to more than :data:`MAX_ALIAS_NODES` nodes."""

    def __init__(self, line: int, nodes: int) -> None:
        super().__init__(f"its aliases (*name) expand to more than {nodes} nodes at line {line}; "
                         "an alias bomb? write the values out instead")
        self.problem = str(self)
        self.problem_mark = None


class YamlLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader, the base of every YAML read in mapcal, with an alias budget.

    Plain scalars written as YAML 1.2 floats (:data:`YAML12_FLOAT`: ``5e-2``,
    ``1e-05``, ``+1.0e+3``, ``.5``) are floats, as yaml-cpp reads them; quoted
    scalars stay strings.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._alias_nodes = 0
        self._node_sizes: dict[int, int] = {}

    def _size(self, node: yaml.Node) -> int:
        """Nodes below and including ``node`` as expanded (memoised: linear in distinct nodes)."""
        stack: list[tuple[yaml.Node, bool]] = [(node, False)]
        while stack:
            cur, done = stack.pop()
            if id(cur) in self._node_sizes:
                continue
            if isinstance(cur, yaml.ScalarNode):
                self._node_sizes[id(cur)] = 1
                continue
            children = [c for pair in cur.value for c in pair] if isinstance(cur, yaml.MappingNode) \
                else list(cur.value)
            if done:
                self._node_sizes[id(cur)] = 1 + sum(self._node_sizes.get(id(c), 1) for c in children)
            else:
                stack.append((cur, True))
                stack.extend((c, False) for c in children if id(c) not in self._node_sizes)
        return self._node_sizes[id(node)]

    def compose_node(self, parent: yaml.Node | None,
                     index: yaml.Node | int | None) -> yaml.Node:
        # index: the key node in a mapping, the position in a sequence, None at the root
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            anchored = self.anchors.get(event.anchor)
            if anchored is not None:
                self._alias_nodes += self._size(anchored)
                if self._alias_nodes > MAX_ALIAS_NODES:
                    raise AliasBudgetError(event.start_mark.line + 1, MAX_ALIAS_NODES)
        return super().compose_node(parent, index)


def _construct_text(loader: YamlLoader, node: yaml.ScalarNode) -> str:
    """A YAML string, refused when it holds a lone surrogate (not encodable as UTF-8)."""
    value = str(loader.construct_scalar(node))
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise yaml.constructor.ConstructorError(
            None, None, f"the string holds a lone UTF-16 surrogate (U+{ord(value[exc.start]):04X}), "
            "which is not text; write the character itself", node.start_mark) from None
    return value


YamlLoader.add_constructor("tag:yaml.org,2002:str", _construct_text)
YamlLoader.add_implicit_resolver("tag:yaml.org,2002:float", YAML12_FLOAT, list("-+0123456789."))


def parse_yaml(text: str) -> Any:
    """Parse one YAML document with :class:`YamlLoader` (safe: plain data only).

    Raises ``yaml.YAMLError`` for malformed text, and :class:`AliasBudgetError`
    (a ``yaml.YAMLError``) when aliases expand beyond :data:`MAX_ALIAS_NODES`
    nodes (callers turn both into an :class:`~mapcal.errors.InputError`
    naming the file).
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


def plain_float(value: float) -> str:
    """A float as a plain decimal every YAML reader takes as a float.

    The shortest digits that read back as the same float, in positional
    notation (never an exponent: PyYAML's YAML 1.1 resolver reads ``1e-05``
    as a string) and always with a decimal point (``1.0``, ``0.00001``);
    ``.inf`` / ``.nan`` for non-finite values.

    >>> [plain_float(v) for v in (1e-05, 0.05, -0.55, 3.0, 1e21)]
    ['0.00001', '0.05', '-0.55', '3.0', '1000000000000000000000.0']
    """
    import math

    import numpy as np

    v = float(value)
    if math.isnan(v):
        return ".nan"
    if math.isinf(v):
        return ".inf" if v > 0 else "-.inf"
    return str(np.format_float_positional(v, unique=True, trim="0"))


class PlainDumper(yaml.SafeDumper):
    """PyYAML's SafeDumper writing floats with :func:`plain_float` (no exponents).

    It resolves plain scalars as :class:`YamlLoader` reads them, so a string
    that :class:`YamlLoader` would take for a YAML 1.2 float (``"1e5"``,
    ``"0E0"``) is written quoted and reads back as the same string.
    """


def _represent_float(dumper: yaml.SafeDumper, value: float) -> yaml.ScalarNode:
    return dumper.represent_scalar("tag:yaml.org,2002:float", plain_float(value))


PlainDumper.add_representer(float, _represent_float)
PlainDumper.add_implicit_resolver("tag:yaml.org,2002:float", YAML12_FLOAT, list("-+0123456789."))


def dump_yaml(data: Any, **options: Any) -> str:
    """``yaml.dump`` with :class:`PlainDumper` (safe types only; floats as plain decimals)."""
    return yaml.dump(data, Dumper=PlainDumper, **options)
