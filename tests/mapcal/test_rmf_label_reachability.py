"""The Open-RMF office: calibrate's label check takes the building, not the free space around it.

The scan's largest free area is outside the building; both labelled rooms (``coe``, ``lounge``)
are inside and joined (``mapcal route "from coe to lounge"`` finds a way), so calibrate must not
say they "may be unreachable" (a new user's review).
"""

from __future__ import annotations

import pytest

from mapcal.calibrate import CalibrationOptions
from mapcal.jobs.calibration import run_calibration
from mapcal.nav.route import plan_route

from .test_rmf_office import make_office_inputs


def test_rooms_inside_the_building_are_not_called_unreachable(shared_dir, tmp_path):
    rmf = shared_dir / "data" / "formats" / "rmf"
    if not (rmf / "office.png").is_file():
        pytest.skip("the Open-RMF office drawing is not in ../shared")
    inputs = make_office_inputs(rmf, tmp_path)
    run = run_calibration(inputs["layout.yaml"], inputs["sensor_map.yaml"], inputs["vlp.csv"],
                          inputs["slam.tum"], CalibrationOptions())
    labels = {lab.id: lab for lab in run.labels}
    fused = run.calibration.fused_map
    assert fused is not None
    # independent truth: the planner joins the two rooms on the fused map
    assert plan_route(fused, (labels["coe"].x, labels["coe"].y),
                      (labels["lounge"].x, labels["lounge"].y)).reachable
    assert not [n for n in run.label_notes if "not connected" in n], run.label_notes
