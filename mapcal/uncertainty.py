"""Placement uncertainty of labels (docs/method.md 6.6): key-point noise and model error through the fit.

Everything comes from what a user has (the streams, the marks, the fit's
residuals); the same code runs for every plan.

1. **Key-point noise, measured in the streams** (:func:`keypoint_noise`). Each
   paired observation gives the mismatch between the VLP fix carried into the
   SLAM frame and the SLAM pose at the same time; its scatter under one light
   (VLP noise plus SLAM jitter) over the number of fixes is the noise of that
   landmark's centre. What repeats within one visit (drift) does not average
   out: the residuals of the rigid VLP-to-SLAM fit over all lights (2K - 3
   degrees of freedom, K >= 2) are added as a floor. A mark given in whole
   pixels adds the quantisation (1/sqrt(12) px); finer marks are taken as exact.
2. **The plan's unmodelled aspect ratio** (``FitNoise.aspect_sigma``). A
   similarity takes the plan as drawn to scale; its error away from the
   landmarks is then the aspect ratio it cannot fit, which no stream shows.
   Its uncertainty is the ratio (and its standard error) the axis-scale fit of
   >= 3 well-spread landmarks shows; with fewer, the prior
   :data:`ASPECT_PRIOR` (0.5 %); an aspect fitted to the walls gets
   :data:`ASPECT_SIGMA` (1 %). An axis-scale fit leaves only shear, not modelled
   a priori (with redundancy it shows in the misfit, step 4).
3. **Through the fit** (:func:`label_covariances`): a parametric bootstrap.
   The key points are perturbed by their noise, the plan stretched by a drawn
   aspect error, the same model refitted and the labels mapped; the spread of
   the labels is their covariance.
4. **Inflated by the model error** the misfit shows: when the fit has
   redundancy, the key points' observed misfit (mapped mark against VLP
   position, sum of squares) is compared with what the assumed noise alone
   leaves (the draws' mean misfit minus the observed one: the draws perturb
   data that already hold it). When it exceeds the 95th percentile of the
   noise-only misfit (a chi-square test by the draws), the covariance is scaled
   by observed / expected: a rough plan, shear, drift, a misplaced mark the
   consensus kept.

``r95_m`` is the radius about the label holding 95 % of the bootstrap's
positions, times the inflation's square root. Measured coverage (true label
within ``r95_m``) is in the README's accuracy table (``benchmarks/accuracy.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mapcal.errors import DegenerateGeometryError
from mapcal.transform import SimilarityTransform, apply

#: Bootstrap draws (the 95th percentile of 400 draws is within a few per cent).
DRAWS = 400
#: Noise of a mark given in whole pixels (a click): the quantisation, 1/sqrt(12) px per axis.
#: Marks given to a fraction of a pixel are taken as exact (their error shows in the misfit).
MARK_NOISE_PX = 1.0 / np.sqrt(12.0)
#: Relative uncertainty of a plan aspect ratio fitted to the walls (the search's
#: step is 0.1 %; walls drawn a pixel off over a room give about 1 %).
ASPECT_SIGMA = 0.01
#: Prior relative uncertainty (1 sigma) of the aspect ratio of a plan that a similarity fit
#: takes as drawn to scale, when neither the landmarks (fewer than 3 well spread) nor the walls
#: measure it: a drawing to scale holds its aspect ratio to about 0.5 % (a plan stretched more
#: shows it in the walls, and the map-aspect search then fits it).
ASPECT_PRIOR = 0.005


def keypoint_noise(landmark_id: np.ndarray, mismatch: np.ndarray, names: Sequence[str],
                   rigid_residuals: np.ndarray | None = None) -> np.ndarray:
    """Standard deviation (per axis, metres) of each key point's centre.

    Parameters
    ----------
    landmark_id : ndarray of shape (N,), str
        Landmark of each paired observation.
    mismatch : ndarray of shape (N, 2)
        VLP fix carried into the SLAM frame minus the SLAM position, metres.
    names : sequence of str
        The key points' landmarks, in the order wanted.
    rigid_residuals : ndarray of shape (K,), optional
        Residuals (metres) of the rigid VLP-to-SLAM fit of the key points; with
        K >= 2 (2K - 3 degrees of freedom) they give a floor for errors common to one
        visit (drift).

    Returns
    -------
    ndarray of shape (len(names),)
        Metres per axis.
    """
    ids = np.asarray(landmark_id).astype(str)
    out = np.zeros(len(names))
    floor2 = 0.0
    if rigid_residuals is not None and len(rigid_residuals) >= 2:
        dof = 2 * len(rigid_residuals) - 3
        floor2 = float(np.sum(np.asarray(rigid_residuals) ** 2)) / dof / 2.0
    for k, name in enumerate(names):    # one iteration per landmark
        d = mismatch[ids == str(name)]
        if len(d) == 0:
            out[k] = np.sqrt(floor2)
            continue
        mad = np.median(np.abs(d - np.median(d, axis=0)))
        scatter = 1.4826 * float(mad)
        out[k] = float(np.sqrt(scatter ** 2 / len(d) + floor2))
    return out


@dataclass(frozen=True)
class LabelUncertainty:
    """Covariance and 95 % radius of map positions (:func:`label_covariances`).

    Attributes
    ----------
    cov : ndarray of shape (N, 2, 2)
        Map frame, m².
    r95_m : ndarray of shape (N,)
        Metres.
    inflation : float
        Variance factor applied for model error (>= 1).
    """

    cov: np.ndarray
    r95_m: np.ndarray
    inflation: float


@dataclass(frozen=True)
class FitNoise:
    """The key points of a fit and their measured noise, for the bootstrap.

    Attributes
    ----------
    model_class : type
        Estimator class (``from_estimate``), e.g. :class:`~mapcal.transform.AxisScaleTransform`.
    layout_px : ndarray of shape (K, 2)
        Layout key points used by the fit (inliers), after ``pre``.
    slam_xy : ndarray of shape (K, 2)
        Their SLAM centres, metres.
    vlp_xy : ndarray of shape (K, 2) or None
        Their VLP (world) centres, metres; None without world coordinates.
    sigma_slam_m, sigma_vlp_m : ndarray of shape (K,)
        Noise per axis of each centre, metres.
    slam_to_sensor_px, sensor_px_to_slam : ndarray of shape (3, 3)
        The sensor map's pixel <-> SLAM-frame transforms.
    slam_to_map : ndarray of shape (3, 3)
        Used as is when ``vlp_xy`` is None (else refitted per draw).
    kwargs : dict
        Extra ``from_estimate`` arguments.
    pre : ndarray of shape (3, 3)
        Applied to layout pixels before the fit (``layout_px`` already has it).
    aspect_sigma : float
        Relative uncertainty of an aspect ratio in ``pre`` (0 when none was fitted).
    mark_sigma_px : ndarray of shape (K,) or None
        Noise of each landmark's mark on the plan, layout pixels per axis (None: 0).
    """

    model_class: Any   # an estimator class (from_estimate); see mapcal.robust.EstimatorClass
    layout_px: np.ndarray
    slam_xy: np.ndarray
    vlp_xy: np.ndarray | None
    sigma_slam_m: np.ndarray
    sigma_vlp_m: np.ndarray
    slam_to_sensor_px: np.ndarray
    sensor_px_to_slam: np.ndarray
    slam_to_map: np.ndarray
    kwargs: dict[str, bool]
    pre: np.ndarray
    aspect_sigma: float = 0.0
    mark_sigma_px: np.ndarray | None = None

    def layout_to_map(self, src: np.ndarray, slam: np.ndarray,
                      vlp: np.ndarray | None) -> np.ndarray:
        """Layout px -> map metres (3×3) fitted to these key points, as :func:`calibrate` does."""
        sensor = apply(self.slam_to_sensor_px, slam)
        fit = self.model_class.from_estimate(src, sensor, **self.kwargs)
        return self.slam_to_map_of(slam, vlp) @ self.sensor_px_to_slam @ fit.params

    def slam_to_map_of(self, slam: np.ndarray, vlp: np.ndarray | None) -> np.ndarray:
        """SLAM -> map (3×3) as :meth:`layout_to_map` takes it for these centres."""
        if vlp is None:
            return self.slam_to_map
        w2s = SimilarityTransform.from_estimate(vlp, slam, estimate_scale=False).params
        return np.linalg.inv(w2s)

    def target(self) -> np.ndarray:
        """Where the key points belong in the map frame: their VLP positions (or SLAM ones)."""
        if self.vlp_xy is not None:
            return self.vlp_xy
        return apply(self.slam_to_map, self.slam_xy)


def label_covariances(noise: FitNoise, layout_uv: np.ndarray, *, draws: int = DRAWS,
                      seed: int = 0) -> LabelUncertainty:
    """Covariance of map positions of layout pixels from the key-point noise (bootstrap).

    Each draw perturbs the key points' SLAM and VLP centres (and the marks by
    :data:`MARK_NOISE_PX`) by their noise and refits both the VLP-to-SLAM frame
    and the plan fit, so errors the two fits share cancel as they do in the
    calibration; with ``aspect_sigma`` the plan (key points and labels) is
    stretched along v by a drawn aspect error. The covariance is inflated by
    the ratio of the key points' observed misfit (mapped mark against VLP
    position) to the misfit the noise alone leaves, when a chi-square test by
    the draws shows it (above their 95th percentile): the model error.

    Parameters
    ----------
    noise : FitNoise
    layout_uv : ndarray of shape (N, 2)
        Layout pixels (the labels).
    draws : int
        Bootstrap draws.
    seed : int
        Random seed (results are reproducible).

    Returns
    -------
    LabelUncertainty
    """
    uv = apply(noise.pre, np.asarray(layout_uv, dtype=float).reshape(-1, 2))
    rng = np.random.default_rng(seed)
    src, k = noise.layout_px, len(noise.layout_px)
    mark = np.zeros(k) if noise.mark_sigma_px is None else noise.mark_sigma_px
    fitted = noise.layout_to_map(src, noise.slam_xy, noise.vlp_xy)
    observed = float(np.sum((apply(fitted, src) - noise.target()) ** 2))
    # the same key points where the fit puts them (no misfit): their draws show the misfit
    # the assumed noise alone leaves
    map_c = apply(fitted, src)
    slam_c = apply(np.linalg.inv(noise.slam_to_map_of(noise.slam_xy, noise.vlp_xy)), map_c)
    vlp_c = None if noise.vlp_xy is None else map_c
    positions, noise_only = [], []
    for _ in range(draws):   # two small fits per draw
        d_mark = rng.normal(0.0, 1.0, src.shape) * mark[:, None]
        stretch = np.ones(2)
        if noise.aspect_sigma > 0:   # an aspect ratio nothing fixes exactly: its own uncertainty
            stretch[1] += rng.normal(0.0, noise.aspect_sigma)
        e_slam = rng.normal(0.0, 1.0, (k, 2)) * noise.sigma_slam_m[:, None]
        e_vlp = rng.normal(0.0, 1.0, (k, 2)) * noise.sigma_vlp_m[:, None]
        d_src, d_uv = (src + d_mark) * stretch, uv * stretch
        try:
            m = noise.layout_to_map(d_src, noise.slam_xy + e_slam,
                                    None if noise.vlp_xy is None else noise.vlp_xy + e_vlp)
            vlp = None if vlp_c is None else vlp_c + e_vlp
            m_c = noise.layout_to_map(d_src, slam_c + e_slam, vlp)
        except DegenerateGeometryError:
            continue
        positions.append(apply(m, d_uv))
        target = apply(noise.slam_to_map, slam_c + e_slam) if vlp is None else vlp
        noise_only.append(float(np.sum((apply(m_c, d_src) - target) ** 2)))
    if len(positions) < draws // 2:
        raise DegenerateGeometryError("the key points cannot be refitted under their noise "
                                      "(degenerate geometry): no label uncertainty")
    p = np.stack(positions)                      # (B, N, 2)
    dev = p - p.mean(axis=0)
    cov = np.einsum("bni,bnj->nij", dev, dev) / (len(p) - 1)
    expected = float(np.mean(noise_only))
    # model error only when the misfit is beyond what the measured noise gives 19 times in 20
    # (a chi-square test by the draws); then the covariance is scaled by observed / expected
    shown = expected > 1e-12 and observed > float(np.percentile(noise_only, 95))
    factor = max(1.0, observed / expected) if shown else 1.0
    r95 = np.sqrt(factor) * np.percentile(np.hypot(dev[..., 0], dev[..., 1]), 95, axis=0)
    return LabelUncertainty(cov=cov * factor, r95_m=r95, inflation=factor)


def fit_noise_from_streams(landmark_id: np.ndarray, vlp_xy: np.ndarray, slam_xy: np.ndarray,
                           world_to_slam: np.ndarray | None, names: Sequence[str],
                           key_vlp_xy: np.ndarray, key_slam_xy: np.ndarray,
                           spread_m: np.ndarray, n_obs: np.ndarray, *,
                           model_class: Any, layout_px: np.ndarray,
                           sensor_px_to_slam: np.ndarray, slam_to_map: np.ndarray,
                           pre: np.ndarray | None = None, kwargs: dict[str, bool] | None = None,
                           marks_px: np.ndarray | None = None,
                           aspect_sigma: float | None = None) -> FitNoise:
    """The :class:`FitNoise` of a calibration, with the key-point noise measured in the streams.

    Parameters
    ----------
    landmark_id, vlp_xy, slam_xy : ndarray of shape (N,), (N, 2), (N, 2)
        The paired observations: landmark, VLP fix (world, m), SLAM position (SLAM frame, m).
    world_to_slam : ndarray of shape (3, 3) or None
        The rigid VLP-to-SLAM fit; None without landmark world coordinates
        (then each key point's noise is its SLAM spread over the root of its count).
    names : sequence of str
        The key points used by the fit.
    key_vlp_xy, key_slam_xy : ndarray of shape (K, 2)
        Their VLP (world) and SLAM centres, metres.
    spread_m, n_obs : ndarray of shape (K,)
        SLAM spread (m) and count of each.
    model_class, kwargs
        The fit's estimator and its ``from_estimate`` extras.
    layout_px : ndarray of shape (K, 2)
        The layout key points.
    sensor_px_to_slam, slam_to_map : ndarray of shape (3, 3)
        Sensor pixel -> SLAM metres; SLAM -> map.
    pre : ndarray of shape (3, 3), optional
        Applied to layout pixels before the fit (a plan aspect ratio fixed by walls).
    marks_px : ndarray of shape (K, 2), optional
        The landmarks' marks as given; whole-pixel marks get :data:`MARK_NOISE_PX`.
    aspect_sigma : float, optional
        Relative uncertainty of the plan's aspect ratio the fit does not determine
        (drawn in the bootstrap); default :data:`ASPECT_SIGMA` with ``pre``, else 0.
    """
    pre_m = np.eye(3) if pre is None else np.asarray(pre, dtype=float)
    if world_to_slam is not None:
        mismatch = apply(world_to_slam, vlp_xy) - slam_xy
        rigid = np.hypot(*(apply(world_to_slam, key_vlp_xy) - key_slam_xy).T)
        # the per-fix scatter averages out; what the rigid fit cannot explain (drift) is SLAM's
        sigma_fix = keypoint_noise(landmark_id, mismatch, names)
        sigma_slam = keypoint_noise(landmark_id, mismatch, names, rigid)
        vlp_keys: np.ndarray | None = np.asarray(key_vlp_xy, dtype=float)
    else:
        sigma_fix = sigma_slam = np.asarray(spread_m, float) / np.sqrt(np.maximum(n_obs, 1))
        vlp_keys = None
    return FitNoise(model_class=model_class, layout_px=apply(pre_m, layout_px),
                    slam_xy=np.asarray(key_slam_xy, dtype=float), vlp_xy=vlp_keys,
                    sigma_slam_m=np.maximum(sigma_slam, 0.002),
                    sigma_vlp_m=np.maximum(sigma_fix, 0.002),
                    slam_to_sensor_px=np.linalg.inv(sensor_px_to_slam),
                    sensor_px_to_slam=np.asarray(sensor_px_to_slam, dtype=float),
                    slam_to_map=np.asarray(slam_to_map, dtype=float), kwargs=dict(kwargs or {}),
                    pre=pre_m, aspect_sigma=(aspect_sigma if aspect_sigma is not None
                                             else ASPECT_SIGMA if pre is not None else 0.0),
                    mark_sigma_px=None if marks_px is None else np.where(
                        np.all(np.asarray(marks_px) == np.round(marks_px), axis=1),
                        MARK_NOISE_PX, 0.0))
