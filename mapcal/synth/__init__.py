"""Synthetic building scenarios with ground truth (``mapcal synth``).

A scenario is what a real user has -- a floor plan, a SLAM sensor map, VLP
observations and SLAM poses -- plus the truth behind them. Modules, one job
each: :mod:`~mapcal.synth.world` (geometry and raster), :mod:`~mapcal.synth.tour`
(lights, route, kinematics), :mod:`~mapcal.synth.lidar` (ray casting, log-odds
mapping), :mod:`~mapcal.synth.floorplan`, :mod:`~mapcal.synth.streams`,
:mod:`~mapcal.synth.truth`, :mod:`~mapcal.synth.scenario` (orchestration) and
:mod:`~mapcal.synth.preview` (side-by-side PNG).
"""

from mapcal.synth.params import SynthParams
from mapcal.synth.scenario import Scenario, generate, write_scenario

__all__ = ["Scenario", "SynthParams", "generate", "write_scenario"]
