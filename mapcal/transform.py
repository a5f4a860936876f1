"""2-D transforms and their estimators: homogeneous helpers, similarity, axis-scale, thesis.

Robust fitting over these estimators (RANSAC, leave-one-out) is in :mod:`mapcal.robust`.

All points are arrays of shape (N, 2); all matrices are 3×3 homogeneous and
act on column vectors ``(x, y, 1)``. Angles are radians; a positive angle
turns +x towards +y (counter-clockwise in a y-up frame, clockwise as seen on
screen in a v-down pixel frame).

Estimators are small classes, as scikit-image's: ``from_estimate(src,
dst, weights=None, names=None)`` builds the least-squares fit or raises
:class:`~mapcal.errors.DegenerateGeometryError` naming the key points and the
axis; ``__call__`` maps points; ``inverse`` is the inverse transform;
``residuals(src, dst)`` gives the distance per point; ``params`` is the 3×3
matrix.

Models (``dst ≈ T(src)``):

- :class:`SimilarityTransform`: ``dst = s R(θ) src + t`` (4 DOF), Umeyama [1]_.
- :class:`AxisScaleTransform`: ``dst = R(θ) diag(s_x, s_y) src + t`` (5 DOF):
  a scale per *source* axis (the floor plan's u and v), then a rotation.
- :class:`ThesisTransform`: the thesis' chapter-5 procedure (docs/method.md):
  rotation = circular mean of pairwise key-point line angles, per-axis scale
  ratios weighted by extent, mean-offset translation.

References
----------
.. [1] S. Umeyama, "Least-squares estimation of transformation parameters
   between two point patterns", IEEE TPAMI 13(4):376-380, 1991, eqs. (34)-(43).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Self

import numpy as np

from mapcal.errors import DegenerateGeometryError

# --------------------------------------------------------------------------- 3x3 helpers


def translation(tx: float, ty: float) -> np.ndarray:
    """Homogeneous translation by (tx, ty)."""
    return np.array([[1.0, 0.0, tx], [0.0, 1.0, ty], [0.0, 0.0, 1.0]])


def rotation(theta: float) -> np.ndarray:
    """Homogeneous rotation by ``theta`` radians about the origin (+x towards +y)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def scaling(sx: float, sy: float | None = None) -> np.ndarray:
    """Homogeneous scaling by ``sx`` along x and ``sy`` (default ``sx``) along y."""
    return np.diag([sx, sx if sy is None else sy, 1.0])


_translation, _rotation = translation, rotation   # for methods whose parameters shadow the names


def rotation_about(theta: float, centre: Sequence[float]) -> np.ndarray:
    """Rotation by ``theta`` about ``centre`` (the thesis' ``T2 R T1``, eqs. 5-7..5-9)."""
    cx, cy = float(centre[0]), float(centre[1])
    return translation(cx, cy) @ rotation(theta) @ translation(-cx, -cy)


def compose(*matrices: np.ndarray) -> np.ndarray:
    """Product ``m1 @ m2 @ ... @ mk``: the right-most transform is applied first."""
    out = np.eye(3)
    for m in matrices:
        out = out @ np.asarray(m, dtype=float)
    return out


def apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 3×3 affine ``matrix`` to ``points`` of shape (N, 2) (or (2,)); returns a new array."""
    m = np.asarray(matrix, dtype=float)
    p = np.asarray(points, dtype=float)
    return p @ m[:2, :2].T + m[:2, 2]


def se2_matrix(x: float, y: float, yaw: float) -> np.ndarray:
    """Homogeneous matrix of the SE(2) pose (x, y, yaw): rotate by yaw, then translate."""
    return translation(x, y) @ rotation(yaw)


def se2_from_matrix(matrix: np.ndarray) -> tuple[float, float, float]:
    """(x, y, yaw) of a rigid 3×3 matrix (the rotation part is re-orthogonalised by atan2)."""
    m = np.asarray(matrix, dtype=float)
    return float(m[0, 2]), float(m[1, 2]), float(math.atan2(m[1, 0], m[0, 0]))


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Angles wrapped to [-π, π)."""
    if np.ndim(angle):
        return (np.asarray(angle, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi
    return (float(angle) + math.pi) % (2.0 * math.pi) - math.pi


def wrap_heading(angle: float) -> float:
    """A heading (radians) wrapped to (-π, π]; headings already there are returned unchanged.

    The convention of poses (labels, route starts and goals): +π stays +π, -π becomes +π.

    >>> wrap_heading(9.0)
    2.7168146928204133
    >>> wrap_heading(-math.pi)
    3.141592653589793
    """
    if -math.pi < angle <= math.pi:
        return angle
    out = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if out == -math.pi else out


def circular_mean(angles: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Mean direction of ``angles`` (radians): ``atan2(Σ w sin, Σ w cos)``.

    A plain mean breaks across ±π (the mean of 179° and −179° is 180°, not 0°).

    Raises
    ------
    DegenerateGeometryError
        The angles cancel out (no mean direction).
    """
    a = np.asarray(angles, dtype=float)
    w = np.ones_like(a) if weights is None else np.asarray(weights, dtype=float)
    s, c = float(np.sum(w * np.sin(a))), float(np.sum(w * np.cos(a)))
    if math.hypot(s, c) <= 1e-12 * max(1.0, float(np.sum(np.abs(w)))):
        raise DegenerateGeometryError("pairwise key-point angles cancel out: no mean rotation")
    return math.atan2(s, c)


# --------------------------------------------------------------------------- checks


def point_names(names: Sequence[str] | None, n: int) -> list[str]:
    """Key-point names for messages: the given names as text, else ``#0``, ``#1``, ..."""
    return [str(x) for x in names] if names is not None else [f"#{i}" for i in range(n)]


def _as_points(src: Any, dst: Any, weights: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.asarray(src, dtype=float)
    b = np.asarray(dst, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2 or b.shape != a.shape:
        raise DegenerateGeometryError(f"key points must be two arrays of shape (N, 2), got "
                                      f"{a.shape} and {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise DegenerateGeometryError("key points contain NaN or infinite coordinates")
    w = np.ones(len(a)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (len(a),) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise DegenerateGeometryError("weights must be finite, non-negative, one per key point")
    return a, b, w / w.sum()


#: How errors name each model: as ``--model`` / ``--method`` spell it.
_MODEL_NAMES = {"SimilarityTransform": "the similarity model (rotation, one scale)",
                "AxisScaleTransform": "the axis-scale model (a scale per plan axis)",
                "ThesisTransform": "the thesis method"}


def _require_count(cls_name: str, n: int, need: int, names: list[str]) -> None:
    if n < need:
        listed = ", ".join(names) or "none"
        raise DegenerateGeometryError(
            f"{_MODEL_NAMES.get(cls_name, cls_name)} needs at least {need} key points "
            f"(landmarks), got {n} ({listed}); observe more landmarks or choose a model with "
            "fewer parameters")


def _coincidence_scale(a: np.ndarray) -> float:
    return 1e-6 * max(1.0, float(np.max(np.abs(a))) if a.size else 1.0)


def _check_spread(cls_name: str, a: np.ndarray, w: np.ndarray, names: list[str], which: str) -> None:
    centred = a - w @ a
    rms = math.sqrt(float(w @ np.sum(centred**2, axis=1)))
    if rms <= _coincidence_scale(a):
        raise DegenerateGeometryError(
            f"{_MODEL_NAMES.get(cls_name, cls_name)}: the {which} key points of landmarks "
            f"{', '.join(names)} coincide; at least two must be apart")


def _spread_axes(a: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted covariance eigenvalues (ascending) and eigenvectors of points ``a``."""
    centred = a - w @ a
    cov = (centred * w[:, None]).T @ centred
    return np.linalg.eigh(cov)


# --------------------------------------------------------------------------- transforms


class AffineTransform:
    """A 2-D affine transform given by its 3×3 matrix.

    Parameters
    ----------
    matrix : array_like of shape (3, 3)
        Homogeneous matrix with last row (0, 0, 1).

    Examples
    --------
    >>> t = AffineTransform(translation(1.0, 2.0))
    >>> t(np.array([[0.0, 0.0]]))
    array([[1., 2.]])
    >>> t.inverse(np.array([[1.0, 2.0]]))
    array([[0., 0.]])
    """

    min_samples = 3

    def __init__(self, matrix: np.ndarray | None = None) -> None:
        m = np.eye(3) if matrix is None else np.array(matrix, dtype=float)
        if m.shape != (3, 3) or not np.isfinite(m).all() or not np.allclose(m[2], [0.0, 0.0, 1.0]):
            raise ValueError(f"matrix must be a finite 3x3 affine matrix, got {m!r}")
        if abs(np.linalg.det(m[:2, :2])) <= 1e-15 * max(1.0, float(np.abs(m[:2, :2]).max())) ** 2:
            raise DegenerateGeometryError(f"transform matrix is singular: {m[:2, :2].tolist()}")
        m.setflags(write=False)
        self._params = m

    @property
    def params(self) -> np.ndarray:
        """The 3×3 homogeneous matrix (read-only)."""
        return self._params

    @classmethod
    def identity(cls) -> Self:
        """The identity transform of this class."""
        return cls(np.eye(3))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Map ``points`` of shape (N, 2) (or (2,)); returns a new array."""
        return apply(self._params, points)

    @property
    def inverse(self) -> AffineTransform:
        """The inverse transform (a plain affine transform)."""
        return AffineTransform(np.linalg.inv(self._params))

    def residuals(self, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
        """Distance ``|T(src_i) − dst_i|`` per point, shape (N,), in ``dst`` units."""
        return np.linalg.norm(self(np.asarray(src, dtype=float)) - np.asarray(dst, dtype=float), axis=1)

    @property
    def linear(self) -> np.ndarray:
        """The 2×2 linear part (copy)."""
        return np.array(self._params[:2, :2])

    @property
    def translation(self) -> np.ndarray:
        """Translation (tx, ty) in ``dst`` units."""
        return np.array(self._params[:2, 2])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._params.tolist()!r})"


class SimilarityTransform(AffineTransform):
    """Rotation, isotropic scale and translation: ``dst = s R(θ) src + t`` (4 DOF).

    Parameters
    ----------
    matrix : array_like of shape (3, 3), optional
        Homogeneous matrix; or give the keyword parameters instead (never both).
    scale : float
        ``dst`` units per ``src`` unit.
    rotation : float
        θ in radians, +x towards +y.
    translation : sequence of 2 floats
        t in ``dst`` units.

    Examples
    --------
    >>> src = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 5.0]])
    >>> t = SimilarityTransform(scale=0.05, rotation=math.pi / 2, translation=(1.0, 2.0))
    >>> fit = SimilarityTransform.from_estimate(src, t(src))
    >>> bool(np.allclose(fit.params, t.params))
    True
    >>> SimilarityTransform.from_estimate(src[:1], src[:1], names=["7"])
    Traceback (most recent call last):
    ...
    mapcal.errors.DegenerateGeometryError: the similarity model (rotation, one scale) needs at least 2
    key points (landmarks), got 1 (7); observe more landmarks or choose a model with fewer parameters
    """

    min_samples = 2

    def __init__(self, matrix: np.ndarray | None = None, *, scale: float | None = None,
                 rotation: float | None = None, translation: Sequence[float] | None = None) -> None:
        keywords = (scale, rotation, translation)
        if matrix is not None and any(k is not None for k in keywords):
            raise ValueError("give either matrix or scale/rotation/translation, not both")
        if matrix is None:
            s = 1.0 if scale is None else float(scale)
            th = 0.0 if rotation is None else float(rotation)
            tx, ty = (0.0, 0.0) if translation is None else (float(translation[0]), float(translation[1]))
            matrix = np.array([[s * math.cos(th), -s * math.sin(th), tx],
                               [s * math.sin(th), s * math.cos(th), ty], [0.0, 0.0, 1.0]])
        super().__init__(matrix)

    @property
    def scale(self) -> float:
        """Isotropic scale, ``dst`` units per ``src`` unit."""
        return float(math.sqrt(abs(np.linalg.det(self._params[:2, :2]))))

    @property
    def rotation(self) -> float:
        """Rotation θ in radians (+x towards +y)."""
        return float(math.atan2(self._params[1, 0], self._params[0, 0]))

    @property
    def inverse(self) -> SimilarityTransform:
        """The inverse similarity."""
        return SimilarityTransform(np.linalg.inv(self._params))

    @classmethod
    def from_estimate(cls, src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None,
                      names: Sequence[str] | None = None, *, estimate_scale: bool = True) -> Self:
        """Weighted least-squares similarity (Umeyama 1991, eqs. 34-43).

        Parameters
        ----------
        src, dst : ndarray of shape (N, 2)
            Corresponding points, N ≥ 2 (any consistent units).
        weights : ndarray of shape (N,), optional
            Non-negative weight per pair (default equal).
        names : sequence of str, optional
            Landmark ids, for error messages.
        estimate_scale : bool
            False fits a rigid transform (scale 1).

        Raises
        ------
        DegenerateGeometryError
            Fewer than 2 points, or all ``src`` (or ``dst``) points coincide.
        """
        a, b, w = _as_points(src, dst, weights)
        nm = point_names(names, len(a))
        _require_count(cls.__name__, int(np.count_nonzero(w)), cls.min_samples, nm)
        _check_spread(cls.__name__, a, w, nm, "source")
        _check_spread(cls.__name__, b, w, nm, "target")
        return cls(_umeyama(a, b, w, estimate_scale))


def _umeyama(a: np.ndarray, b: np.ndarray, w: np.ndarray, estimate_scale: bool) -> np.ndarray:
    """Umeyama's closed form with weights ``w`` (summing to 1); returns the 3×3 matrix."""
    mu_a, mu_b = w @ a, w @ b
    ca, cb = a - mu_a, b - mu_b
    cov = (cb * w[:, None]).T @ ca                         # eq. (38): Σ_xy
    u, d, vt = np.linalg.svd(cov)
    sign = np.diag([1.0, 1.0 if np.linalg.det(u) * np.linalg.det(vt) >= 0 else -1.0])   # eq. (39)
    rot = u @ sign @ vt                                     # eq. (40)
    var_a = float(w @ np.sum(ca**2, axis=1))                # eq. (36)
    s = float(np.trace(np.diag(d) @ sign)) / var_a if estimate_scale else 1.0   # eq. (42)
    if s <= 0:
        raise DegenerateGeometryError("key points are mirrored between the two maps: "
                                      "no proper similarity fits them")
    out = np.eye(3)
    out[:2, :2] = s * rot
    out[:2, 2] = mu_b - s * rot @ mu_a                      # eq. (41)
    return out


class AxisScaleTransform(AffineTransform):
    """Rotation after a scale per source axis: ``dst = R(θ) diag(s_x, s_y) src + t`` (5 DOF).

    The floor-plan model of docs/method.md: rough plans are stretched differently
    along their own u and v axes, so the scales act on ``src`` axes.

    Parameters
    ----------
    matrix : array_like of shape (3, 3), optional
        Homogeneous matrix of this form; or the keyword parameters (never both).
    scales : sequence of 2 floats
        (s_x, s_y) > 0, ``dst`` units per ``src`` unit along src x and y.
    rotation : float
        θ in radians.
    translation : sequence of 2 floats

    Examples
    --------
    >>> src = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 5.0], [4.0, 4.0]])
    >>> t = AxisScaleTransform(scales=(0.05, 0.07), rotation=2.5, translation=(1.0, -2.0))
    >>> fit = AxisScaleTransform.from_estimate(src, t(src))
    >>> bool(np.allclose(fit.params, t.params))
    True
    >>> AxisScaleTransform.from_estimate(src[:3] * [1, 0], src[:3], names="abc")
    Traceback (most recent call last):
    ...
    mapcal.errors.DegenerateGeometryError: the axis-scale model (a scale per plan axis): landmarks a, b, c do
    not span the source y axis
    (spread 0 against 4.7 along x); add a landmark off that line or use the similarity model
    """

    min_samples = 3

    def __init__(self, matrix: np.ndarray | None = None, *, scales: Sequence[float] | None = None,
                 rotation: float | None = None, translation: Sequence[float] | None = None) -> None:
        keywords = (scales, rotation, translation)
        if matrix is not None and any(k is not None for k in keywords):
            raise ValueError("give either matrix or scales/rotation/translation, not both")
        if matrix is None:
            sx, sy = (1.0, 1.0) if scales is None else (float(scales[0]), float(scales[1]))
            th = 0.0 if rotation is None else float(rotation)
            tx, ty = (0.0, 0.0) if translation is None else (float(translation[0]), float(translation[1]))
            matrix = compose(_translation(tx, ty), _rotation(th), scaling(sx, sy))
        super().__init__(matrix)

    @property
    def rotation(self) -> float:
        """Rotation θ in radians (direction of the image of the src x axis)."""
        return float(math.atan2(self._params[1, 0], self._params[0, 0]))

    @property
    def scales(self) -> tuple[float, float]:
        """(s_x, s_y): lengths of the images of the src unit axes, ``dst`` units."""
        lin = self._params[:2, :2]
        return float(np.hypot(*lin[:, 0])), float(np.hypot(*lin[:, 1]))

    @classmethod
    def from_estimate(cls, src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None,
                      names: Sequence[str] | None = None) -> Self:
        """Weighted least-squares axis-scale fit, in closed form.

        For fixed θ the scales are linear: with centred points a, b,
        ``s_x(θ) = e·p / X``, ``s_y(θ) = e·q / Y`` where e = (cos θ, sin θ),
        p = (Σ a_x b_x, Σ a_x b_y), q = (Σ a_y b_y, −Σ a_y b_x), X = Σ a_x², Y = Σ a_y²
        (weighted sums). The residual is then ``Σ|b|² − eᵀ M e`` with
        ``M = p pᵀ / X + q qᵀ / Y``, so the optimal e is M's leading eigenvector.

        Parameters
        ----------
        src, dst : ndarray of shape (N, 2)
            Corresponding points, N ≥ 3, not collinear; ``src`` must spread
            along both of its axes.
        weights : ndarray of shape (N,), optional
        names : sequence of str, optional
            Landmark ids, for error messages.

        Raises
        ------
        DegenerateGeometryError
            Too few points, coincident or collinear points, an axis no pair
            spans, or a mirrored fit.
        """
        a, b, w = _as_points(src, dst, weights)
        nm = point_names(names, len(a))
        _require_count(cls.__name__, int(np.count_nonzero(w)), cls.min_samples, nm)
        _check_spread(cls.__name__, a, w, nm, "source")
        ca, cb = a - w @ a, b - w @ b
        x_var, y_var = float(w @ ca[:, 0] ** 2), float(w @ ca[:, 1] ** 2)
        for axis, var, other in (("x", x_var, y_var), ("y", y_var, x_var)):
            if var <= (0.05**2) * other:
                raise DegenerateGeometryError(
                    f"{_MODEL_NAMES[cls.__name__]}: landmarks {', '.join(nm)} do not span the "
                    f"source {axis} axis "
                    f"(spread {math.sqrt(var):.2g} against {math.sqrt(other):.2g} along "
                    f"{'y' if axis == 'x' else 'x'}); add a landmark off that line or use the "
                    "similarity model")
        evals, _ = _spread_axes(a, w)
        if evals[0] <= (0.05**2) * evals[1]:
            raise DegenerateGeometryError(
                f"{cls.__name__}: landmarks {', '.join(nm)} are collinear; add a landmark off "
                "their line or use the similarity model")
        p = np.array([w @ (ca[:, 0] * cb[:, 0]), w @ (ca[:, 0] * cb[:, 1])])
        q = np.array([w @ (ca[:, 1] * cb[:, 1]), -(w @ (ca[:, 1] * cb[:, 0]))])
        m = np.outer(p, p) / x_var + np.outer(q, q) / y_var
        e = np.linalg.eigh(m)[1][:, 1]
        if e @ p / x_var + e @ q / y_var < 0:
            e = -e
        sx, sy = float(e @ p / x_var), float(e @ q / y_var)
        if sx <= 0 or sy <= 0:
            raise DegenerateGeometryError(
                f"{cls.__name__}: landmarks {', '.join(nm)} give a mirrored or collapsed fit "
                f"(scales {sx:.3g}, {sy:.3g}); check the landmark ids and pixels")
        theta = math.atan2(e[1], e[0])
        lin = rotation(theta)[:2, :2] @ np.diag([sx, sy])
        out = np.eye(3)
        out[:2, :2] = lin
        out[:2, 2] = w @ b - lin @ (w @ a)
        return cls(out)


class ThesisTransform(AffineTransform):
    """The thesis' chapter-5 calibration between two pixel frames (docs/method.md, corrected).

    Given key points ``src`` (layout pixels) and ``dst`` (sensor-map pixels):

    1. orientation: for every pair (i, j) the line angle on each map; the
       sensor map is rotated by ``φ = α_l − α_s`` (eq. 5-8), averaged over all
       pairs as a circular mean;
    2. scale (eq. 5-15, corrected to ``S = diag(du_s/du_l, dv_s/dv_l)``): per
       layout axis, pairwise ratios weighted by each pair's extent on that axis
       (``Σ du_s / Σ |du_l|``); refused when no pair spans an axis. With
       ``isotropic=True`` one scale ``Σ |d_s| / Σ |d_l|``;
    3. alignment (eq. 5-20): translate by the mean key-point offset.

    The result maps layout pixels onto sensor pixels:
    ``dst = R(−φ) (S src + t)``.

    Examples
    --------
    >>> src = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 80.0]])
    >>> true = SimilarityTransform(scale=1.2, rotation=-3.0, translation=(5.0, 7.0))
    >>> fit = ThesisTransform.from_estimate(src, true(src))
    >>> bool(np.allclose(fit.params, true.params))
    True

    On a plan stretched differently along its axes the pairwise line angles
    differ between the maps by more than the rotation, so step 1 is biased;
    :class:`AxisScaleTransform` fits the same model without that bias.
    """

    min_samples = 2

    def __init__(self, matrix: np.ndarray | None = None, *,
                 sensor_rotation: float | None = None, scales: Sequence[float] | None = None) -> None:
        super().__init__(matrix)
        self._sensor_rotation = -math.atan2(self._params[1, 0], self._params[0, 0]) \
            if sensor_rotation is None else float(sensor_rotation)
        lin = self._params[:2, :2]
        self._scales = (float(np.hypot(*lin[:, 0])), float(np.hypot(*lin[:, 1]))) \
            if scales is None else (float(scales[0]), float(scales[1]))

    @property
    def sensor_rotation(self) -> float:
        """φ = α_l − α_s, radians: the rotation applied to the sensor map (eq. 5-8)."""
        return self._sensor_rotation

    @property
    def rotation(self) -> float:
        """Rotation of the layout → sensor mapping, −φ."""
        return -self._sensor_rotation

    @property
    def scales(self) -> tuple[float, float]:
        """(S_u, S_v): sensor pixels per layout pixel along the layout's u and v."""
        return self._scales

    @classmethod
    def from_estimate(cls, src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None,
                      names: Sequence[str] | None = None, *, isotropic: bool = False) -> Self:
        """Run the thesis procedure on key points ``src`` (layout px) → ``dst`` (sensor px).

        ``weights`` is accepted for interface compatibility and ignored (the
        thesis weighs every pair equally for the angle, by extent for the scale).

        Raises
        ------
        DegenerateGeometryError
            Fewer than 2 key points, coincident key points, or (per-axis scale)
            an axis that no pair spans.
        """
        a, b, _ = _as_points(src, dst, weights)
        nm = point_names(names, len(a))
        _require_count(cls.__name__, len(a), cls.min_samples, nm)
        _check_spread(cls.__name__, a, np.full(len(a), 1.0 / len(a)), nm, "layout")
        _check_spread(cls.__name__, b, np.full(len(a), 1.0 / len(a)), nm, "sensor")
        i, j = np.triu_indices(len(a), k=1)
        d_l, d_s = a[j] - a[i], b[j] - b[i]
        len_l, len_s = np.hypot(*d_l.T), np.hypot(*d_s.T)
        tiny = _coincidence_scale(np.concatenate([a, b]))
        ok = (len_l > tiny) & (len_s > tiny)
        # angle of each key-point line against the −u axis, in the sense +u towards +v
        alpha_l = np.arctan2(-d_l[ok, 1], -d_l[ok, 0])
        alpha_s = np.arctan2(-d_s[ok, 1], -d_s[ok, 0])
        phi = circular_mean(alpha_l - alpha_s)
        d_sr = d_s @ rotation(phi)[:2, :2].T                   # sensor pair vectors after rotation
        if isotropic:
            s_u = s_v = float(len_s[ok].sum() / len_l[ok].sum())
        else:
            s_u, s_v = (_axis_ratio(d_l[:, k], d_sr[:, k], len_l, axis, nm, i, j)
                        for k, axis in ((0, "u"), (1, "v")))
        scale = np.diag([s_u, s_v])
        b_rot = b @ rotation(phi)[:2, :2].T
        t = np.mean(b_rot - a @ scale.T, axis=0)              # eq. 5-20: mean offset
        inner = np.eye(3)
        inner[:2, :2], inner[:2, 2] = scale, t
        return cls(rotation(-phi) @ inner, sensor_rotation=phi, scales=(s_u, s_v))


def _axis_ratio(d_l: np.ndarray, d_s: np.ndarray, len_l: np.ndarray, axis: str,
                names: list[str], i: np.ndarray, j: np.ndarray) -> float:
    """Extent-weighted ratio Σ sign(d_l) d_s / Σ |d_l| on one layout axis."""
    extent = np.abs(d_l)
    if extent.max() <= 0.1 * len_l.max():
        pairs = ", ".join(f"{names[a]}-{names[b]}" for a, b in zip(i, j, strict=True))
        raise DegenerateGeometryError(
            f"the thesis method: no landmark pair spans the layout {axis} axis (pairs {pairs}: "
            f"largest |d{axis}| {extent.max():.3g} px of {len_l.max():.3g} px); per-axis scale is "
            "ill-conditioned - add a landmark off that line or use --model similarity")
    ratio = float(np.sum(np.sign(d_l) * d_s) / np.sum(extent))
    if ratio <= 0:
        raise DegenerateGeometryError(
            f"the thesis method: key points give a negative scale along the layout {axis} axis "
            f"({ratio:.3g}); check the landmark ids and pixels")
    return ratio


#: The estimator classes by model name (``--model``).
MODELS: dict[str, type[SimilarityTransform] | type[AxisScaleTransform]] = {
    "similarity": SimilarityTransform,
    "axis-scale": AxisScaleTransform,
}
