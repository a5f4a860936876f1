"""Curve fits for LED outlines: circles (plain, fixed radius, RANSAC) and the direct ellipse fit.

The thesis fits the implicit conic of eq. 3-9 (``A x^2 + 2B xy + C y^2 + 2D x +
2E y - 1 = 0``) and reads the centre and axes from eqs. 3-10..3-13. The
numerator of eqs. 3-12/3-13 is misprinted: the conic's value at the centre is
``-(A x0^2 + 2B x0 y0 + C y0^2 + 1)``, so the numerator must read ``... + 1``, not
``... - 1``. The sign pairing as printed (``+`` root for the major axis) holds
only when the coordinate origin lies outside the ellipse (pixel coordinates
with the origin at the image corner, the thesis's case), where the ``-1``
normalisation makes the quadratic form negative definite; with the origin
inside it the signs swap. The ``-1`` normalisation also fails for conics
through the origin, so :func:`fit_ellipse_direct` uses the direct
least-squares fit of Fitzgibbon, Pilu & Fisher (1999) in the numerically
stable form of Halir & Flusser (1998) on centred, scaled points, and
:func:`conic_geometry` reads the centre and axes from the general conic via
its eigen-decomposition, whatever the sign or the origin.

In mapcal's pipeline the outline is first mapped into world-aligned
("rectified") coordinates with the known tilt, where a circular LED is an
exact circle; :func:`fit_circle` and :func:`ransac_circle` fit it there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mapcal.errors import InputError


@dataclass(frozen=True)
class Circle:
    """A circle: centre (cx, cy) and radius r, in the units of the fitted points."""

    cx: float
    cy: float
    r: float

    def residuals(self, xy: np.ndarray) -> np.ndarray:
        """Signed distances of points (N, 2) from the circle (positive outside)."""
        return np.hypot(xy[:, 0] - self.cx, xy[:, 1] - self.cy) - self.r


@dataclass(frozen=True)
class Ellipse:
    """An ellipse: centre, full major and minor axis lengths, major-axis angle (rad from +x)."""

    cx: float
    cy: float
    major: float
    minor: float
    angle: float


def fit_circle(xy: np.ndarray, radius: float | None = None, iterations: int = 8) -> Circle:
    """Least-squares circle through points, optionally with a known radius.

    An algebraic (Kasa) fit starts Gauss-Newton iterations on the geometric
    distances ``|p - c| - r``; with ``radius`` given only the centre is solved
    for, which stays well posed on short arcs.

    Parameters
    ----------
    xy : ndarray of shape (N, 2)
        N >= 3 points (N >= 2 with ``radius``).
    radius : float, optional
        Known radius (same units).
    iterations : int
        Gauss-Newton steps.

    Returns
    -------
    Circle

    Raises
    ------
    InputError
        Too few or collinear points.

    Examples
    --------
    >>> a = np.linspace(0, 2, 20)
    >>> c = fit_circle(np.column_stack([3 + 2 * np.cos(a), -1 + 2 * np.sin(a)]))
    >>> round(c.cx, 6), round(c.cy, 6), round(c.r, 6)
    (3.0, -1.0, 2.0)
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) < (2 if radius is not None else 3):
        raise InputError("circle fit needs at least 3 points")
    mean = xy.mean(axis=0)
    p = xy - mean
    A = np.column_stack([p, np.ones(len(p))])
    b = (p ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2] / 2
    r = float(np.sqrt(max(sol[2] + c @ c, 1e-300)))
    if not np.all(np.isfinite(c)):
        raise InputError("circle fit: points are collinear")
    if radius is not None:
        r = float(radius)
    for _ in range(iterations):
        d = p - c
        dist = np.hypot(d[:, 0], d[:, 1])
        dist = np.maximum(dist, 1e-12)
        res = dist - r
        J = -d / dist[:, None]
        if radius is None:
            J = np.column_stack([J, -np.ones(len(p))])
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        c = c + step[:2]
        if radius is None:
            r = float(r + step[2])
        if np.abs(step).max() < 1e-12 * max(r, 1e-12):
            break
    return Circle(float(c[0] + mean[0]), float(c[1] + mean[1]), abs(r))


def _circles_through(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray) -> np.ndarray:
    """Circumcircles (M, 3) = (cx, cy, r) of point triples (M, 2) each; NaN when collinear."""
    ax, ay = p1[:, 0], p1[:, 1]
    bx, by = p2[:, 0] - ax, p2[:, 1] - ay
    cx, cy = p3[:, 0] - ax, p3[:, 1] - ay
    d = 2 * (bx * cy - by * cx)
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (cy * (bx ** 2 + by ** 2) - by * (cx ** 2 + cy ** 2)) / d
        uy = (bx * (cx ** 2 + cy ** 2) - cx * (bx ** 2 + by ** 2)) / d
    return np.column_stack([ux + ax, uy + ay, np.hypot(ux, uy)])


def _circles_with_radius(p1: np.ndarray, p2: np.ndarray, r: float) -> np.ndarray:
    """Both circles (2M, 3) of radius ``r`` through point pairs; NaN where the chord > 2r."""
    mid = 0.5 * (p1 + p2)
    d = p2 - p1
    half = 0.5 * np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.sqrt(r ** 2 - half ** 2)
        n = np.column_stack([-d[:, 1], d[:, 0]]) / (2 * half[:, None])
    c = np.concatenate([mid + h[:, None] * n, mid - h[:, None] * n])
    return np.column_stack([c, np.full(len(c), r)])


def ransac_circle(xy: np.ndarray, threshold: float, rng: np.random.Generator,
                  radius: float | None = None, trials: int = 96) -> np.ndarray:
    """Inlier mask of the circle with the largest consensus (vectorised over all trials).

    Parameters
    ----------
    xy : ndarray of shape (N, 2)
    threshold : float
        Largest |distance| of an inlier, units of ``xy``.
    rng : numpy.random.Generator
    radius : float, optional
        Known radius: hypotheses from point pairs instead of triples.
    trials : int

    Returns
    -------
    ndarray of shape (N,), bool
        All False when no hypothesis could be formed.
    """
    n = len(xy)
    k = 2 if radius is not None else 3
    if n < k:
        return np.zeros(n, dtype=bool)
    idx = np.stack([rng.integers(0, n, trials) for _ in range(k)], axis=1)
    if radius is not None:
        hyp = _circles_with_radius(xy[idx[:, 0]], xy[idx[:, 1]], radius)
    else:
        hyp = _circles_through(xy[idx[:, 0]], xy[idx[:, 1]], xy[idx[:, 2]])
    hyp = hyp[np.all(np.isfinite(hyp), axis=1)]
    if len(hyp) == 0:
        return np.zeros(n, dtype=bool)
    dist = np.abs(np.hypot(xy[None, :, 0] - hyp[:, 0:1], xy[None, :, 1] - hyp[:, 1:2])
                  - hyp[:, 2:3])
    inl = dist <= threshold
    best = int(np.argmax(inl.sum(axis=1)))
    return np.asarray(inl[best])


def fit_ellipse_direct(xy: np.ndarray) -> np.ndarray:
    """Direct least-squares ellipse fit (Fitzgibbon et al. 1999; Halir & Flusser 1998).

    Parameters
    ----------
    xy : ndarray of shape (N, 2)
        N >= 5 points on the outline.

    Returns
    -------
    ndarray of shape (6,)
        Conic ``(a, b, c, d, e, f)`` with ``a x^2 + b xy + c y^2 + d x + e y + f = 0``
        in the coordinates of ``xy``, normalised to unit norm.

    Raises
    ------
    InputError
        Fewer than 5 points, or no ellipse fits them (degenerate).
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 5:
        raise InputError(f"ellipse fit needs at least 5 boundary points, got {len(xy)}")
    mean = xy.mean(axis=0)
    scale = float(np.sqrt(((xy - mean) ** 2).sum(axis=1).mean())) or 1.0
    x, y = ((xy - mean) / scale).T
    D1 = np.column_stack([x * x, x * y, y * y])
    D2 = np.column_stack([x, y, np.ones_like(x)])
    S1, S2, S3 = D1.T @ D1, D1.T @ D2, D2.T @ D2
    try:
        T = -np.linalg.solve(S3, S2.T)
    except np.linalg.LinAlgError as exc:
        raise InputError("ellipse fit: boundary points are degenerate") from exc
    M = S1 + S2 @ T
    M = np.array([M[2] / 2, -M[1], M[0] / 2])
    w, v = np.linalg.eig(M)
    v = np.real(v)
    cond = 4 * v[0] * v[2] - v[1] ** 2
    ok = np.flatnonzero(cond > 0)
    if len(ok) == 0:
        raise InputError("ellipse fit: no ellipse fits the boundary points")
    a1 = v[:, ok[0]]
    a2 = T @ a1
    A, B, C, D, E, F = np.concatenate([a1, a2])
    # undo the normalisation x' = (x - m) / s
    mx, my, s = mean[0], mean[1], scale
    conic = np.array([
        A / s ** 2, B / s ** 2, C / s ** 2,
        (-2 * A * mx - B * my) / s ** 2 + D / s,
        (-2 * C * my - B * mx) / s ** 2 + E / s,
        (A * mx ** 2 + B * mx * my + C * my ** 2) / s ** 2 - (D * mx + E * my) / s + F,
    ])
    return conic / np.linalg.norm(conic)


def conic_geometry(conic: np.ndarray) -> Ellipse:
    """Centre, axes and angle of the ellipse ``a x^2 + b xy + c y^2 + d x + e y + f = 0``.

    In the thesis's notation (eq. 3-9, ``A = a/k``, ``B = b/2k``, ...): the centre
    is eqs. 3-10/3-11, the full axes are ``2 sqrt(-f0 / lambda)`` with ``f0`` the
    conic's value at the centre and ``lambda`` the eigenvalues of
    ``[[a, b/2], [b/2, c]]`` (eqs. 3-12/3-13 corrected, see the module note); the
    conic is first given the sign that makes that matrix positive definite.

    Raises
    ------
    InputError
        When the conic is not a real ellipse.
    """
    if conic[0] + conic[2] < 0:  # make the quadratic form positive definite
        conic = -np.asarray(conic, dtype=float)
    a, b, c, d, e, f = (float(v) for v in conic)
    M = np.array([[a, b / 2], [b / 2, c]])
    det = float(np.linalg.det(M))
    if det <= 0:
        raise InputError("conic is not an ellipse")
    x0, y0 = np.linalg.solve(M, [-d / 2, -e / 2])
    f0 = d / 2 * x0 + e / 2 * y0 + f
    lam, vec = np.linalg.eigh(M)
    if f0 * lam[0] >= 0:
        raise InputError("conic is an imaginary ellipse")
    axes = 2 * np.sqrt(-f0 / lam)
    major_vec = vec[:, 0]  # smaller eigenvalue -> longer axis
    return Ellipse(float(x0), float(y0), float(axes[0]), float(axes[1]),
                   float(np.arctan2(major_vec[1], major_vec[0])))


def arc_coverage(xy: np.ndarray, cx: float, cy: float, bins: int = 36) -> float:
    """Fraction of ``bins`` equal angular sectors around (cx, cy) that hold a point."""
    ang = np.arctan2(xy[:, 1] - cy, xy[:, 0] - cx)
    k = np.floor((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    return float(len(np.unique(k)) / bins)
