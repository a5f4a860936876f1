"""Label uncertainty of a wall-refined fit (docs/method.md 6.6) against synthetic ground truth.

Three noisy key points fix a similarity to about a pixel; the plan's walls, drawn exactly as
the sensor map shows them, fix it far better. When the refinement is kept, ``r95_m`` must
describe the refined transform: smaller than the landmark fit's, and still holding the truth.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from mapcal.refine import plan_wall_points, refine_on_walls, wall_segments
from mapcal.transform import SimilarityTransform, apply
from mapcal.uncertainty import FitNoise, label_covariances

from .room_plans import rooms

FREE, OCC, UNK = 254, 0, 205
KP = np.array([[60.0, 60.0], [340.0, 80.0], [200.0, 330.0]])      # key points, layout px
RES = 0.05                                                           # sensor m / px


def test_wall_segments_split_at_corners_and_keep_straight_walls_whole():
    img = np.full((200, 200), FREE, np.uint8)
    cv2.rectangle(img, (20, 20), (180, 180), OCC, 3)          # one room: four walls
    labels = wall_segments(plan_wall_points(img, 0.65, 0.196))
    # each face of each wall is one segment: 4 walls x (inner, outer face) at most
    assert 4 <= labels.max() + 1 <= 8


def _one_case(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Errors (m) of the landmark and the refined fit at 50 labels, and their r95 (m)."""
    rng = np.random.default_rng(seed)
    plan = rooms(furniture=False)
    truth = SimilarityTransform(scale=0.6, rotation=0.2, translation=(60.0, 20.0))
    sensor = cv2.warpAffine(plan, truth.params[:2], (320, 320), flags=cv2.INTER_NEAREST,
                            borderValue=UNK)
    sigma_px = np.full(3, 1.5)                                # key-point noise, sensor px
    marked = truth(KP) + rng.normal(0.0, 1.0, KP.shape) * sigma_px[:, None]
    fit = SimilarityTransform.from_estimate(KP, marked)
    ref = refine_on_walls(plan_wall_points(plan, 0.65, 0.196), sensor, 0.65, 0.196, False, RES,
                          fit, True, KP, marked, sigma_px)
    assert ref.applied and ref.wall_information is not None
    px_to_slam = np.array([[RES, 0.0, 1.0], [0.0, -RES, 16.0], [0.0, 0.0, 1.0]])
    noise = FitNoise(model_class=SimilarityTransform, layout_px=KP,
                     slam_xy=apply(px_to_slam, marked), vlp_xy=None,
                     sigma_slam_m=sigma_px * RES, sigma_vlp_m=np.zeros(3),
                     slam_to_sensor_px=np.linalg.inv(px_to_slam), sensor_px_to_slam=px_to_slam,
                     slam_to_map=np.eye(3), kwargs={}, pre=np.eye(3))
    labels = np.random.default_rng(0).uniform(40, 360, (50, 2))
    landmark = label_covariances(noise, labels, draws=200, seed=seed)
    refined = label_covariances(replace(noise, wall=ref.wall_information), labels, draws=200,
                                seed=seed)
    true_xy = apply(px_to_slam @ truth.params, labels)
    err_lm = np.hypot(*(apply(px_to_slam @ fit.params, labels) - true_xy).T)
    err = np.hypot(*(apply(px_to_slam @ ref.transform.params, labels) - true_xy).T)
    return err_lm, err, landmark.r95_m, refined.r95_m


def test_refined_r95_is_smaller_and_still_covers_the_truth():
    cases = [_one_case(seed) for seed in range(8)]
    err_lm, err, r95_lm, r95 = (np.concatenate(a) for a in zip(*cases, strict=True))
    # the walls determine the fit better than the landmarks ...
    assert np.median(err) < 0.7 * np.median(err_lm)
    # ... so the refined radius is smaller ...
    assert np.median(r95) < 0.7 * np.median(r95_lm)
    # ... and still holds where the labels truly are, under the refined transform
    assert np.mean(err <= r95) >= 0.8
