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
    return yaml.load(text, Loader=YamlLoader)  # noqa: S506 - YamlLoader is a SafeLoader
