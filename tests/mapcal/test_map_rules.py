"""map_server rules users trip over: free_thresh 0.25, ROS 1's strict negate/mode, colour luma."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mapcal.errors import InputError
from mapcal.gridmap import load_map
from mapcal.imageio import luminance
from mapcal.occupancy import occupancy_from_image


def _map(tmp_path, gray, **fields):
    cv2.imwrite(str(tmp_path / "m.png"), gray)
    body = {"image": "m.png", "resolution": 0.05, "origin": "[0, 0, 0]", "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196, **fields}
    (tmp_path / "m.yaml").write_text("".join(f"{k}: {v}\n" for k, v in body.items()))
    return tmp_path / "m.yaml"


def test_free_thresh_025_warns_that_unknown_reads_free(tmp_path):
    gray = np.array([[205, 254], [0, 205]], np.uint8)
    m = load_map(_map(tmp_path, gray, free_thresh=0.25))
    assert (m.to_occupancy_grid() == 0).sum() == 3        # loads as Nav2 loads it ...
    (w,) = m.warnings                                      # ... with the warning
    assert "free_thresh 0.25" in w and "205 as FREE (2 such pixels" in w and "0.196" in w
    assert load_map(_map(tmp_path, gray)).warnings == ()


def test_free_thresh_025_on_the_real_depot_map(shared_dir):
    m = load_map(shared_dir / "data/ros_maps/nav2_bringup_depot/depot.yaml")
    assert len(m.warnings) == 1 and "as FREE" in m.warnings[0]


@pytest.mark.parametrize("field,value,needle", [
    ("negate", "true", "negate"), ("negate", "false", "negate"),
    ("mode", "Trinary", "mode"), ("mode", "SCALE", "mode"),
])
def test_ros1_refuses_what_map_server_refuses(tmp_path, field, value, needle):
    path = _map(tmp_path, np.full((2, 2), 254, np.uint8), **{field: value})
    load_map(path)                                         # Nav2 accepts it
    with pytest.raises(InputError, match=needle):
        load_map(path, dialect="ros1")


def test_ros1_accepts_its_own_spelling(tmp_path):
    path = _map(tmp_path, np.full((2, 2), 254, np.uint8), negate=1, mode="trinary")
    assert load_map(path, dialect="ros1").negate is True


def test_nav2_reads_colour_as_rec601_luma():
    # pure green 0.587 * 255 = 149.7 -> 150 luma (mean: 85); blue 0.114 -> 29 (mean: 85)
    px = np.zeros((1, 3, 3), np.uint8)
    px[0, 0] = (0, 255, 0)
    px[0, 1] = (0, 0, 255)
    px[0, 2] = (200, 200, 200)
    gray, alpha = luminance(px)
    assert gray.tolist() == [[150, 29, 200]] and alpha is None
    nav2 = occupancy_from_image(px, dialect="nav2")
    ros1 = occupancy_from_image(px, dialect="ros1")
    # p = 1 - 150/255 = 0.41 (unknown) under Nav2 jazzy+; the ROS 1 mean 85 gives 0.67 (occupied)
    assert nav2.tolist() == [[-1, 100, -1]] and ros1.tolist() == [[100, 100, -1]]
