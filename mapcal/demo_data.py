"""Where the embedded data is installed: the demo scenario (``maps/demo/``) and ``docs/``."""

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


def docs_text(name: str = "formats.md") -> str:
    """The text of a shipped document (``docs/formats.md``, ``docs/method.md``).

    ``docs/`` installs as the data-only package ``mapcal.docs``, so the
    installed tool can explain its inputs (``mapcal formats``); a source
    checkout reads ``<repo>/docs``.
    """
    here = Path(__file__).resolve().parent
    candidates = [here / "docs", here.parent / "docs"]
    spec = importlib.util.find_spec("mapcal.docs")
    if spec is not None and spec.submodule_search_locations:
        candidates += [Path(loc) for loc in spec.submodule_search_locations]
    for cand in candidates:
        if (cand / name).is_file():
            return (cand / name).read_text(encoding="utf-8")
    raise InputError(f"docs/{name} is not installed; reinstall mapcal from a full checkout")
