"""Robust fitting over the estimator classes of :mod:`mapcal.transform`: RANSAC, leave-one-out, consensus.

Both need only a model class with ``from_estimate(src, dst, weights=None,
names=None)`` and ``residuals(src, dst)`` (:class:`EstimatorClass`); a sample
the class cannot fit (:class:`~mapcal.errors.DegenerateGeometryError`) is
skipped, any other error propagates.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from mapcal.errors import CalibrationError, DegenerateGeometryError
from mapcal.transform import AffineTransform, point_names


class EstimatorClass(Protocol):
    """What :func:`ransac` and :func:`leave_one_out` need from a model class."""

    min_samples: int

    def from_estimate(self, src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None,
                      names: Sequence[str] | None = None) -> AffineTransform: ...


def ransac(data: tuple[np.ndarray, np.ndarray], model_class: Any, min_samples: int,
           residual_threshold: float, max_trials: int = 1000,
           rng: np.random.Generator | int | None = None,
           names: Sequence[str] | None = None) -> tuple[AffineTransform, np.ndarray]:
    """RANSAC fit of ``model_class`` to ``data = (src, dst)``.

    Samples of ``min_samples`` pairs are drawn (all of them when there are no
    more than ``max_trials`` combinations, else at random); a sample that
    raises :class:`DegenerateGeometryError` is skipped. The sample with the
    most inliers (``residual ≤ residual_threshold``; ties: smallest inlier
    residual sum) wins and the model is refitted on its inliers.

    Parameters
    ----------
    data : tuple of two ndarrays of shape (N, 2)
    model_class : class with ``from_estimate`` and ``residuals``
    min_samples : int
        ≥ the model's minimum and < N.
    residual_threshold : float
        Inlier distance, in ``dst`` units, > 0.
    max_trials : int
        ≥ 1.
    rng : numpy Generator, int seed or None
    names : sequence of str, optional
        Landmark ids, for messages.

    Returns
    -------
    model : AffineTransform
    inliers : ndarray of bool, shape (N,)

    Raises
    ------
    ValueError
        Arguments out of range (a bug in the caller).
    CalibrationError
        No sample reaches a consensus of ``min_samples + 1`` inliers.
    """
    src, dst = (np.asarray(d, dtype=float) for d in data)
    n = len(src)
    if not int(min_samples) >= getattr(model_class, "min_samples", 1):
        raise ValueError(f"min_samples must be >= {model_class.min_samples}, got {min_samples}")
    if not min_samples < n:
        raise ValueError(f"ransac needs more pairs ({n}) than min_samples ({min_samples})")
    if not residual_threshold > 0:
        raise ValueError(f"residual_threshold must be > 0, got {residual_threshold}")
    if max_trials < 1:
        raise ValueError(f"max_trials must be >= 1, got {max_trials}")
    nm = point_names(names, n)
    gen = np.random.default_rng(rng)
    if math.comb(n, min_samples) <= max_trials:
        samples: Any = itertools.combinations(range(n), min_samples)
    else:
        samples = (gen.choice(n, size=min_samples, replace=False) for _ in range(max_trials))
    best: tuple[int, float] | None = None
    best_inliers = np.zeros(n, dtype=bool)
    for sample in samples:
        idx = np.asarray(sample)
        try:
            model = model_class.from_estimate(src[idx], dst[idx], names=[nm[k] for k in idx])
        except DegenerateGeometryError:
            continue
        res = model.residuals(src, dst)
        inl = res <= residual_threshold
        score = (int(inl.sum()), -float(res[inl].sum()))
        if best is None or score > best:
            best, best_inliers = score, inl
    if best is None or best[0] < min_samples + 1:
        got = 0 if best is None else best[0]
        raise CalibrationError(
            f"RANSAC found no consensus: at most {got} of {n} landmarks agree within "
            f"{residual_threshold:g}; check the landmark marks or raise the inlier threshold")
    inl_names = [nm[k] for k in np.flatnonzero(best_inliers)]
    model = model_class.from_estimate(src[best_inliers], dst[best_inliers], names=inl_names)
    return model, best_inliers


def leave_one_out(model_class: Any, src: np.ndarray, dst: np.ndarray,
                  weights: np.ndarray | None = None, **kwargs: Any) -> tuple[float | None, ...]:
    """Residual of each pair under the model fitted to all the other pairs.

    Parameters
    ----------
    model_class : estimator class
    src, dst : ndarray of shape (N, 2)
    weights : ndarray of shape (N,), optional
    **kwargs
        Passed to ``from_estimate`` (e.g. ``isotropic`` for the thesis model).

    Returns
    -------
    tuple of float or None
        Distance in ``dst`` units; None where the remaining pairs cannot
        determine the model (too few, or degenerate).
    """
    a, b = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    w = np.ones(len(a)) if weights is None else np.asarray(weights, dtype=float)
    out: list[float | None] = []
    for k in range(len(a)):
        keep = np.arange(len(a)) != k
        try:
            model = model_class.from_estimate(a[keep], b[keep], w[keep], **kwargs)
        except DegenerateGeometryError:
            out.append(None)
            continue
        out.append(float(model.residuals(a[k:k + 1], b[k:k + 1])[0]))
    return tuple(out)


@dataclass(frozen=True)
class Rejection:
    """A landmark :func:`consensus_fit` left out.

    Attributes
    ----------
    index : int
        Position of the pair in the input.
    name : str
        Landmark id.
    loo_residual : float
        Its distance from the fit of the others, ``dst`` units.
    rms_without : float
        RMS residual of the remaining pairs under their own fit, ``dst`` units.
    """

    index: int
    name: str
    loo_residual: float
    rms_without: float


def n_params(model_class: Any) -> int:
    """Free parameters of an estimator class (similarity 4, axis-scale 5, affine 6)."""
    known = {"SimilarityTransform": 4, "ThesisTransform": 4, "AxisScaleTransform": 5,
             "AffineTransform": 6}
    return known.get(getattr(model_class, "__name__", ""), 2 * int(model_class.min_samples))


def consensus_fit(model_class: Any, src: np.ndarray, dst: np.ndarray, threshold: float,
                  noise: float = 0.0, names: Sequence[str] | None = None,
                  min_pairs: int = 4) -> tuple[AffineTransform, np.ndarray, tuple[Rejection, ...]]:
    """Least squares that leaves out pairs their leave-one-out residual shows to be wrong.

    While at least ``min_pairs`` pairs remain, the pair with the largest
    leave-one-out residual ``r`` is left out when the fit of the others holds
    them well and it does not: ``r > max(threshold, 4 · max(s, noise), 3 · r_others)``,
    ``s`` the others' scatter per pair under their own fit (root of twice the
    residual sum of squares over its degrees of freedom, 2 m - parameters) and
    ``r_others`` the largest leave-one-out residual among them (only where each
    of their own leave-one-out fits keeps more pairs than the model's minimum:
    a prediction from a bare minimum swings with the geometry). With
    fewer pairs nothing can be told apart (a wrong pair bends the fit of any
    other subset as much), so nothing is left out.

    Parameters
    ----------
    model_class : estimator class (``from_estimate``, ``residuals``, ``min_samples``)
    src, dst : ndarray of shape (N, 2)
    threshold : float
        Smallest leave-one-out residual that can mark a pair wrong, ``dst`` units, > 0.
    noise : float
        Known key-point noise, ``dst`` units (a floor for ``rms_without``).
    names : sequence of str, optional
        Pair names, for :class:`Rejection`.
    min_pairs : int
        A pair is left out only while at least this many are in play (default 4).

    Returns
    -------
    model : AffineTransform
        Least-squares fit of the pairs kept.
    inliers : ndarray of bool, shape (N,)
    rejected : tuple of Rejection
        In the order they were left out.

    Examples
    --------
    >>> from mapcal.transform import SimilarityTransform
    >>> src = np.array([[0.0, 0.0], [10, 0], [0, 10], [10, 10], [5, 5]])
    >>> dst = src * 2.0
    >>> dst[4] = [40.0, -30.0]                     # one pair marked at the wrong place
    >>> _, inl, out = consensus_fit(SimilarityTransform, src, dst, threshold=1.0)
    >>> inl.tolist(), out[0].index
    ([True, True, True, True, False], 4)
    """
    a, b = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    nm = point_names(names, len(a))
    keep = np.ones(len(a), dtype=bool)
    rejected: list[Rejection] = []
    while keep.sum() >= max(min_pairs, model_class.min_samples + 1):
        idx = np.flatnonzero(keep)
        # the candidate is the pair whose removal leaves the others most consistent (smallest
        # residual sum of squares), not the largest leave-one-out distance: a good pair of
        # high leverage can be farther from a fit the wrong pair bent than the wrong pair is
        fits = _fits_without_each(model_class, a[idx], b[idx])
        if not fits:
            break
        _, pos, fit = min(fits, key=lambda f: f[0])
        worst = int(idx[pos])
        rest = idx[idx != worst]
        worst_r = float(fit.residuals(a[worst:worst + 1], b[worst:worst + 1])[0])
        res2 = fit.residuals(a[rest], b[rest]) ** 2
        rms = float(np.sqrt(np.mean(res2)))
        # their scatter per pair, corrected for the parameters the fit spent on them
        dof = 2 * len(rest) - n_params(model_class)
        scatter = float(np.sqrt(2.0 * np.sum(res2) / dof)) if dof > 0 else rms
        # the others must predict each other well: under model error (a rough plan) every
        # landmark is far from the fit of the rest, and none is singled out. Only where their
        # own leave-one-out fits keep redundancy: with as few pairs as the model needs plus one
        # a prediction swings with the geometry, not with the error
        spread = 0.0
        if len(rest) - 1 > model_class.min_samples:
            others = [r for r in leave_one_out(model_class, a[rest], b[rest]) if r is not None]
            spread = 3.0 * max(others) if others else 0.0
        if not worst_r > max(threshold, 4.0 * max(scatter, noise), spread):
            break
        keep[worst] = False
        rejected.append(Rejection(int(worst), nm[worst], float(worst_r), rms))
    model = model_class.from_estimate(a[keep], b[keep], names=[nm[k] for k in np.flatnonzero(keep)])
    return model, keep, tuple(rejected)


def _fits_without_each(model_class: Any, a: np.ndarray,
                       b: np.ndarray) -> list[tuple[float, int, AffineTransform]]:
    """(residual sum of squares of the others, position, fit of the others) for each pair
    whose others determine the model."""
    out = []
    for k in range(len(a)):      # one small fit per pair
        rest = np.arange(len(a)) != k
        try:
            fit = model_class.from_estimate(a[rest], b[rest])
        except DegenerateGeometryError:
            continue
        out.append((float(np.sum(fit.residuals(a[rest], b[rest]) ** 2)), k, fit))
    return out


def consensus_fit_checked(model_class: Any, src: np.ndarray, dst: np.ndarray,
                          names: Sequence[str], threshold_m: float, resolution: float,
                          warnings: list[str]) -> tuple[AffineTransform, np.ndarray,
                                                        tuple[Rejection, ...]]:
    """:func:`consensus_fit` on key points in sensor pixels, with the user's messages.

    Parameters
    ----------
    model_class : estimator class
    src, dst : ndarray of shape (N, 2)
        Layout pixels and sensor pixels.
    names : sequence of str
        Landmark ids.
    threshold_m : float
        Smallest leave-one-out residual that marks a landmark wrong, metres.
    resolution : float
        Sensor-map metres per pixel.
    warnings : list of str
        Appended to: each landmark left out, named with its residual and the
        RMS without it; with 3 landmarks, that a wrong mark cannot be detected.
    """
    fit, inliers, rejected = consensus_fit(model_class, src, dst, threshold_m / resolution,
                                           names=names)
    for r in rejected:
        warnings.append(
            f"landmark {r.name} looks misplaced: {r.loo_residual * resolution:.2f} m from the fit "
            f"of the others; without it the RMS is {r.rms_without * resolution:.2f} m - check its "
            "pixel and world coordinates (left out of the fit; --no-reject keeps it)")
    if len(src) == 3:
        res = fit.residuals(src, dst) * resolution
        if float(res.max()) > threshold_m:
            warnings.append(
                "with 3 landmarks a wrong mark cannot be detected (no landmark to check the "
                f"others against; largest residual {res.max():.2f} m): add a 4th landmark")
    return fit, inliers, rejected
