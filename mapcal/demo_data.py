"""Where the embedded demo scenario (``maps/demo/`` in the repository) is installed."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mapcal.errors import InputError


def demo_scenario_dir() -> Path:
    """The folder holding the demo scenario (layout.yaml, sensor_map.yaml, vlp.csv, slam.tum, ...).

    It ships as the data-only package ``mapcal.demo_scenario`` (``maps/demo/``
    in the repository); a source checkout without installation falls back to
    ``<repo>/maps/demo``.
    """
    candidates: list[Path] = []
    try:
        candidates.append(Path(str(resources.files("mapcal.demo_scenario"))))
    except (ModuleNotFoundError, TypeError):
        pass
    candidates.append(Path(__file__).resolve().parents[1] / "maps" / "demo")
    for cand in candidates:
        if (cand / "layout.yaml").is_file():
            return cand
    raise InputError("the demo scenario (maps/demo/layout.yaml) is not installed; reinstall "
                     "mapcal from a full checkout, or regenerate it with "
                     "`mapcal synth` (see maps/README.md)")
