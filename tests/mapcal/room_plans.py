"""A synthetic room plan for the wall-refinement tests (drawn with cv2, layout pixels)."""

from __future__ import annotations

import cv2
import numpy as np

FREE, OCC, UNK = 254, 0, 205


def rooms(size: int = 400, *, corridor_wall: bool = True, furniture: bool = True) -> np.ndarray:
    """An outer wall, three partition walls and a long cross wall, 3 px thick, on free floor.

    ``corridor_wall`` adds a short wall at v = 150 (20..200 px), ``furniture`` a
    filled 40 x 30 px block at (150..190, 60..90).
    """
    img = np.full((size, size), FREE, np.uint8)
    cv2.rectangle(img, (20, 20), (size - 20, size - 20), OCC, 3)
    for x in (110, 230, 300):
        cv2.line(img, (x, 20), (x, size - 120), OCC, 3)
    cv2.line(img, (20, 250), (size - 20, 250), OCC, 3)
    if corridor_wall:
        cv2.line(img, (20, 150), (200, 150), OCC, 3)
    if furniture:
        cv2.rectangle(img, (150, 60), (190, 90), OCC, -1)
    return img
