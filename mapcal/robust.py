"""Robust fitting over the estimator classes of :mod:`mapcal.transform`: RANSAC and leave-one-out.

Both need only a model class with ``from_estimate(src, dst, weights=None,
names=None)`` and ``residuals(src, dst)`` (:class:`EstimatorClass`); a sample
the class cannot fit (:class:`~mapcal.errors.DegenerateGeometryError`) is
skipped, any other error propagates.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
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
