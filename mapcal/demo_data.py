"""Where the embedded demo scenario (``maps/demo/`` in the repository) is installed."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from mapcal.errors import InputError


def demo_scenario_dir() -> Path:
    """The folder holding the demo scenario (layout.yaml, sensor_map.yaml, vlp.csv, slam.tum, ...).

    It ships as the data-only package ``mapcal.demo_scenario`` (``maps/demo/``
    in the repository); a source checkout without installation falls back to
    ``<repo>/maps/demo``.
    """
    here = Path(__file__).resolve().parent
    candidates = [here / "demo_scenario",                 # installed wheel: mapcal/demo_scenario/
                  here.parent / "maps" / "demo"]          # source checkout or editable install
    spec = importlib.util.find_spec("mapcal.demo_scenario")
    if spec is not None and spec.submodule_search_locations:   # a data-only (namespace) package
        candidates += [Path(loc) for loc in spec.submodule_search_locations]
    for cand in candidates:
        if (cand / "layout.yaml").is_file():
            return cand
    raise InputError("the demo scenario (maps/demo/layout.yaml) is not installed; reinstall "
                     "mapcal from a full checkout, or regenerate it with "
                     "`mapcal synth` (see maps/README.md)")
