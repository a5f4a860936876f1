"""Synthetic building scenarios with ground truth (``mapcal synth``).

A scenario is what a real user has -- a floor plan, a SLAM sensor map, VLP
observations and SLAM poses -- plus the truth behind them. Modules, one job
each: :mod:`~mapcal.synth.world` (geometry and raster), :mod:`~mapcal.synth.tour`
(lights, route, kinematics), :mod:`~mapcal.synth.lidar` (ray casting, log-odds
mapping), :mod:`~mapcal.synth.floorplan`, :mod:`~mapcal.synth.streams`,
:mod:`~mapcal.synth.truth`, :mod:`~mapcal.synth.scenario` (orchestration) and
:mod:`~mapcal.synth.preview` (side-by-side PNG).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from mapcal.synth.params import SynthParams

if TYPE_CHECKING:
    from mapcal.synth.scenario import Scenario, generate, write_scenario

__all__ = ["Scenario", "SynthParams", "generate", "write_scenario"]

#: Loaded on first use (PEP 562): the scenario modules need OpenCV and SciPy, and importing
#: the package (e.g. for SynthParams in `mapcal synth --help`) must not load them.
_LAZY = {"Scenario": "mapcal.synth.scenario", "generate": "mapcal.synth.scenario",
         "write_scenario": "mapcal.synth.scenario"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mapcal.synth' has no attribute {name!r}")
