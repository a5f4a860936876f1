"""``--model auto``: which model the key points support, and the wall-based aspect fit.

:func:`choose_model` takes the axis-scale model only when at least three
well-spread landmarks show plan axis scales that differ beyond their noise
(:func:`aspect_undetermined` says why not otherwise). When the key points
cannot fix the plan's aspect ratio, :func:`map_aspect_fit` looks for the ratio
that lays the plan's walls onto the sensor map's walls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mapcal.errors import DegenerateGeometryError
from mapcal.gridmap import OccupancyMap
from mapcal.layout import Layout
from mapcal.transform import AxisScaleTransform, SimilarityTransform, apply


def aspect_undetermined(layout_px: np.ndarray, sensor_px: np.ndarray,
                        names: Sequence[str]) -> str | None:
    """Why the key points cannot determine the plan's two axis scales, or None when they can.

    They can when there are at least 3, the axis-scale fit is not
    degenerate, their extent along each plan axis is at least 20 % of the
    other and they are not close to collinear.
    """
    n = len(layout_px)
    if n < 3:
        return f"{n} landmarks: axis-scale needs at least 3 well-spread ones"
    try:
        AxisScaleTransform.from_estimate(layout_px, sensor_px, names=names)
    except DegenerateGeometryError as exc:
        return f"axis-scale is not determined by these landmarks ({exc})"
    a = np.asarray(layout_px, dtype=float)
    ca = a - a.mean(axis=0)
    ext = np.sqrt(np.mean(ca**2, axis=0))
    evals = np.linalg.eigvalsh(ca.T @ ca / n)
    if ext.min() < 0.2 * ext.max() or evals[0] < (0.2**2) * evals[1]:
        return ("landmarks are not well spread over both plan axes "
                f"(extent u {ext[0]:.0f} px, v {ext[1]:.0f} px)")
    return None


def choose_model(layout_px: np.ndarray, sensor_px: np.ndarray, names: Sequence[str],
                 noise_floor_px: float) -> tuple[str, str]:
    """``--model auto``: axis-scale when ≥ 3 well-spread landmarks show unequal axis scales.

    Well spread: the axis-scale fit is not degenerate, the landmarks' extent
    along each plan axis is at least 20 % of the other and they are not close
    to collinear. Significant: the fitted scale ratio differs from 1 by more
    than 3 standard errors (noise from the fit residuals, at least
    ``noise_floor_px``) and by more than 0.5 %.

    Returns
    -------
    model : {"similarity", "axis-scale"}
    reason : str
    """
    n = len(layout_px)
    why_not = aspect_undetermined(layout_px, sensor_px, names)
    if why_not is not None:
        return "similarity", why_not
    ratio, se = axis_scale_ratio(layout_px, sensor_px, noise_floor_px)
    if abs(ratio) > max(3.0 * se, 0.005):
        return "axis-scale", (f"{n} well-spread landmarks; plan axis scales differ by "
                              f"{100 * ratio:+.1f} % (standard error {100 * se:.1f} %)")
    return "similarity", (f"plan axis scales agree within noise ({100 * ratio:+.1f} %, standard "
                          f"error {100 * se:.1f} %): a per-axis scale would fit noise")


def axis_scale_ratio(layout_px: np.ndarray, sensor_px: np.ndarray,
                     noise_floor_px: float) -> tuple[float, float]:
    """The plan's axis-scale ratio the key points show, ``s_u / s_v - 1``, and its standard error.

    From the axis-scale fit of at least 3 key points: the noise per axis is the
    residual RMS over the degrees of freedom (at least ``noise_floor_px``, sensor
    pixels), propagated to each scale through the key points' extent along that axis.

    Raises
    ------
    DegenerateGeometryError
        When the key points cannot fix an axis-scale fit.
    """
    a = np.asarray(layout_px, dtype=float)
    n = len(a)
    ext = np.sqrt(np.mean((a - a.mean(axis=0)) ** 2, axis=0))
    axis = AxisScaleTransform.from_estimate(a, sensor_px)
    sx, sy = axis.scales
    dof = 2 * n - 5
    rss = float(np.sum(axis.residuals(a, sensor_px) ** 2))
    sigma = max(math.sqrt(rss / dof) if dof > 0 else 0.0, noise_floor_px)
    se = math.sqrt((sigma**2 / (n * ext[0] ** 2)) / sx**2 + (sigma**2 / (n * ext[1] ** 2)) / sy**2)
    return float(sx / sy - 1.0), float(se)


def map_aspect_fit(layout: Layout, sensor: OccupancyMap, src: np.ndarray, dst: np.ndarray,
                   max_stretch: float = 0.5) -> tuple[AxisScaleTransform, float, float] | None:
    """Key points plus the maps' walls: the plan aspect ratio that lays walls onto walls.

    Every ratio r = s_v / s_u gives one transform, the least-squares
    similarity of the key points after stretching the plan's v axis by r
    (``Similarity ∘ diag(1, r)``; through both points when there are two). Each is scored by the truncated
    chamfer distance of the plan's occupied pixels to the sensor map's occupied
    cells (truncated at 0.3 m, so text, furniture and unexplored areas weigh
    alike for every r); the best ratio is kept when it lowers the score by at
    least 10 % against r = 1 and is not at the search bound.

    Parameters
    ----------
    layout, sensor
        The maps (layout pixels -> sensor pixels is fitted).
    src, dst : ndarray of shape (N, 2), N >= 2
        Key points, layout pixels and sensor pixels.
    max_stretch : float
        Search r in [1 / (1 + max_stretch), 1 + max_stretch].

    Returns
    -------
    (transform, r, relative score) or None
        None when the maps carry too few walls or no ratio is clearly better.
    """
    import cv2

    from mapcal.warp import classify

    occ_s = classify(sensor.image, sensor.occupied_thresh, sensor.free_thresh, sensor.negate) == 1
    occ_l = classify(layout.image, layout.occupied_thresh, layout.free_thresh) == 1
    if occ_s.sum() < 50 or occ_l.sum() < 50:
        return None
    dist = cv2.distanceTransform(np.where(occ_s, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    tau = max(3.0, 0.3 / sensor.resolution)
    v, u = np.nonzero(occ_l)
    step = max(1, u.size // 40_000)
    pts = np.column_stack([u[::step], v[::step]]).astype(float)

    def candidate(r: float) -> np.ndarray:
        pre = np.diag([1.0, r])
        sim = SimilarityTransform.from_estimate(src @ pre.T, dst)
        return sim.params @ np.diag([1.0, r, 1.0])

    def score(matrix: np.ndarray) -> float:
        q = np.rint(apply(matrix, pts)).astype(np.int64)
        inside = (q[:, 0] >= 0) & (q[:, 0] < dist.shape[1]) & (q[:, 1] >= 0) & (q[:, 1] < dist.shape[0])
        d = np.full(len(q), tau)
        d[inside] = np.minimum(dist[q[inside, 1], q[inside, 0]], tau)
        return float(d.mean())

    lo, hi = -math.log1p(max_stretch), math.log1p(max_stretch)
    grid = np.exp(np.linspace(lo, hi, 81))
    costs = np.array([score(candidate(r)) for r in grid])   # 81 candidates, each vectorised
    k = int(np.argmin(costs))
    if k in (0, len(grid) - 1):
        return None
    fine = np.exp(np.linspace(math.log(grid[k - 1]), math.log(grid[k + 1]), 21))
    fine_costs = np.array([score(candidate(r)) for r in fine])
    best = float(fine[int(np.argmin(fine_costs))])
    base = score(candidate(1.0))
    rel = float(fine_costs.min() / base) if base > 0 else 1.0
    if rel > 0.9:
        return None
    return AxisScaleTransform(candidate(best)), best, rel
