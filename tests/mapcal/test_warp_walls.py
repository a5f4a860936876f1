"""Thin walls survive shrinking (wall rule ``keep``), in both warps, at any angle."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mapcal.errors import InputError
from mapcal.warp import enlarged_canvas, rotation_about_centre, wall_cells, warp_map
from mapcal.warp.classes import code_lut


def room_plan(thickness: int, size: int = 240) -> np.ndarray:
    """A free square room with walls ``thickness`` px thick inside free surroundings."""
    img = np.full((size, size), 254, np.uint8)
    cv2.rectangle(img, (40, 40), (size - 40, size - 40), 0, thickness)
    return img


def held_reference(gray: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int]) -> np.ndarray:
    """Cells holding an occupied pixel, by a literal per-pixel loop (reference)."""
    out = np.zeros(out_shape, bool)
    for v, u in zip(*np.nonzero(gray == 0), strict=True):
        tu = int(np.floor(mat[0, 0] * u + mat[0, 1] * v + mat[0, 2] + 0.5 + 1e-9))
        tv = int(np.floor(mat[1, 0] * u + mat[1, 1] * v + mat[1, 2] + 0.5 + 1e-9))
        if 0 <= tu < out_shape[1] and 0 <= tv < out_shape[0]:
            out[tv, tu] = True
    return out


def shrink(gray: np.ndarray, scale: float, angle_deg: float) -> tuple[np.ndarray, tuple[int, int]]:
    mat = np.diag([scale, scale, 1.0]) @ rotation_about_centre(gray.shape, np.radians(angle_deg))
    return enlarged_canvas(gray.shape, mat, margin=2)


CASES = [(t, s, a) for t in (1, 2, 3) for s, a in ((0.1, 0.0), (0.25, 17.0), (0.4, 45.0),
                                                   (0.6, -63.0), (0.9, 121.0), (0.33, 89.0))]


@pytest.mark.parametrize("thickness,scale,angle", CASES)
@pytest.mark.parametrize("method", ["thesis", "fast"])
def test_every_cell_holding_a_thin_wall_is_kept(thickness, scale, angle, method):
    gray = room_plan(thickness)
    mat, out_shape = shrink(gray, scale, angle)
    held = held_reference(gray, mat, out_shape)
    assert np.array_equal(wall_cells(code_lut(0.65, 0.196, False)[gray], mat, out_shape), held)
    out = warp_map(gray, mat, out_shape, method=method)
    assert held.sum() > 0
    assert np.count_nonzero(out[held] == 0) / held.sum() == 1.0
    # the room stays closed: its free inside is not 4-connected to the free outside
    free = (out == 254).astype(np.uint8)
    _, comp = cv2.connectedComponents(free, connectivity=4)
    centre = np.rint(mat[:2, :2] @ [120.0, 120.0] + mat[:2, 2]).astype(int)
    inside = comp[centre[1], centre[0]]
    assert inside != 0 and inside != comp[0, 0]


@pytest.mark.parametrize("method", ["thesis", "fast"])
def test_the_thesis_average_loses_thin_walls_when_shrinking(method):
    # what ``keep`` fixes: averaging a 2-px wall into ~4-px cells keeps few of them
    gray = room_plan(2)
    mat, out_shape = shrink(gray, 0.25, 17.0)
    held = held_reference(gray, mat, out_shape)
    avg = warp_map(gray, mat, out_shape, method=method, walls="average")
    assert np.count_nonzero(avg[held] == 0) / held.sum() < 0.5


def test_keep_changes_nothing_where_no_wall_is():
    gray = room_plan(2)
    mat, out_shape = shrink(gray, 0.5, 30.0)
    keep, avg = warp_map(gray, mat, out_shape), warp_map(gray, mat, out_shape, walls="average")
    held = held_reference(gray, mat, out_shape)
    assert np.array_equal(keep[~held], avg[~held])


def test_unknown_wall_rule_is_an_input_error():
    with pytest.raises(InputError, match="wall rule"):
        warp_map(room_plan(1), np.eye(3), (240, 240), walls="max")


@pytest.mark.parametrize("scale,angle", [(0.3, 17.0), (1.37, 23.0), (0.8, -50.0)])
@pytest.mark.parametrize("method", ["thesis", "fast"])
def test_scattering_only_pixels_near_other_classes_changes_nothing(scale, angle, method):
    # thick furniture blocks and thin walls: the interior of a block maps to cells both warps
    # already make occupied
    rng = np.random.default_rng(3)
    gray = room_plan(2)
    for x, y, w, h in rng.integers(45, 150, (12, 4)):
        cv2.rectangle(gray, (int(x), int(y)), (int(x + w // 3), int(y + h // 3)), 0, -1)
    mat, out_shape = shrink(gray, scale, angle)
    code = code_lut(0.65, 0.196, False)[gray]
    full, near = wall_cells(code, mat, out_shape), wall_cells(code, mat, out_shape,
                                                               near_other_classes=True)
    assert near.sum() < full.sum()
    avg = warp_map(gray, mat, out_shape, method=method, walls="average")
    with_full = avg.copy()
    with_full[full] = 0
    assert np.array_equal(warp_map(gray, mat, out_shape, method=method), with_full)
