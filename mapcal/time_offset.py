"""The VLP-minus-SLAM clock offset from the streams themselves (DESIGN 4.5, 6.7).

For a candidate offset δ every VLP observation is paired with the SLAM pose
interpolated at ``t_vlp − δ`` (as :func:`mapcal.keypoints.associate` does),
the best rigid transform world -> SLAM is fitted to all pairs of the drive
(closed-form 2-D Procrustes), and the score is the RMS distance left. Only
motion makes the score depend on δ: at the true offset the two streams move
together, at a wrong one they disagree by about speed · error.

:func:`estimate_time_offset` scans ±``max_offset`` at the SLAM sample period
(at most 0.05 s), then refines the best candidate continuously (below the
sample period) by Gauss-Newton on the offset jointly with the rigid
transform: a timing error δ shows as a displacement ``v · δ`` along the
robot's velocity ``v``, so the offset's derivative is the SLAM velocity and
observations count by their speed squared. SLAM drift that is nearly
constant during one pass under a light would look like a time shift there
(it biases a plain rigid fit by a few hundredths of a second on the
synthetic drives), so the refinement treats it as a random translation per
pass, with its variance measured from the per-pass mean residuals
(generalised least squares, :func:`_gn_step`). The uncertainty is the larger
of the Gauss-Newton covariance (observation count reduced by the residuals'
correlation in time) and a delete-a-block jackknife over ten stretches of the
drive. It refuses
(with the reason) when too few observations pair at any offset, when the
robot hardly moved while the VLP observed, when the best offset is at the
edge of the scan, and when the score is too flat to fix it.

:func:`diagnose_disagreement` answers, from the same scan, whether a large
VLP/SLAM disagreement comes from the clock: another offset clearly better (and
which), or timing is not the cause.

Everything is vectorised over candidates × observations (in chunks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.errors import AssociationError, CalibrationError, InputError

#: Fewest paired observations a candidate offset must have to be scored.
MIN_PAIRS = 10
#: RMS robot speed at the observations (m/s) below which the drive is "stationary".
MIN_SPEED = 0.01
#: Largest uncertainty (s, 1 sigma) of an estimate that is still reported.
MAX_SIGMA = 0.25
#: The refinement may move at most ±max(REFINE_PERIODS SLAM periods, REFINE_MIN_S) seconds
#: from the scan's best candidate (farther: the score has no clear minimum there).
REFINE_PERIODS = 6
REFINE_MIN_S = 0.3
#: Stretches of the drive left out one at a time for the jackknife uncertainty.
JACKKNIFE_BLOCKS = 10
#: VLP observations further apart than this (s) belong to different passes under the lights.
PASS_GAP_S = 1.0
#: A pass is cut after this long (s): SLAM drift changes over about a minute.
PASS_MAX_S = 60.0
#: SLAM velocity (for the Gauss-Newton offset derivative) by central difference over ±this (s).
VELOCITY_HALF_S = 0.2
#: Gauss-Newton iterations per stage.
GN_ITERATIONS = 20
_CHUNK = 2_000_000   # candidates x observations per vectorised block


@dataclass(frozen=True, eq=False)
class OffsetScan:
    """Score of candidate offsets.

    Attributes
    ----------
    offsets : ndarray of shape (K,)
        Candidate VLP-minus-SLAM offsets, seconds.
    rms_m : ndarray of shape (K,)
        RMS VLP-to-SLAM distance after the best rigid fit, metres; NaN where
        fewer than :data:`MIN_PAIRS` (or under half the best count of)
        observations pair.
    n_paired : ndarray of shape (K,), int
    """

    offsets: np.ndarray
    rms_m: np.ndarray
    n_paired: np.ndarray

    def best(self) -> int:
        """Index of the lowest score."""
        return int(np.nanargmin(self.rms_m))


@dataclass(frozen=True)
class OffsetEstimate:
    """Result of :func:`estimate_time_offset`.

    Attributes
    ----------
    offset_s : float
        VLP clock minus SLAM clock, seconds.
    sigma_s : float
        1-sigma uncertainty, seconds.
    rms_m : float
        Score at the estimate, metres.
    n_paired : int
        Observations paired at the estimate.
    speed_rms : float
        RMS robot speed at the observations, m/s (what made the offset observable).
    step_s : float
        Coarse scan step (the SLAM sample period, at most 0.05 s).
    """

    offset_s: float
    sigma_s: float
    rms_m: float
    n_paired: int
    speed_rms: float
    step_s: float

    def describe(self) -> str:
        """One sentence for reports."""
        return (f"clock offset (VLP minus SLAM) estimated {self.offset_s:+.3f} s ± "
                f"{self.sigma_s:.3f} s (1 sigma) from {self.n_paired} observations, RMS "
                f"disagreement {self.rms_m:.3f} m (--time-offset auto)")


def _check(vlp_t: np.ndarray, vlp_xy: np.ndarray, slam_t: np.ndarray, slam_xy: np.ndarray,
           max_dt: float) -> None:
    if not (math.isfinite(max_dt) and max_dt >= 0):
        raise InputError(f"--max-dt must be a finite number of seconds >= 0, got {max_dt}")
    if vlp_xy.shape != (vlp_t.size, 2) or slam_xy.shape != (slam_t.size, 2):
        raise InputError("VLP and SLAM streams must be N times with N x 2 positions")
    if slam_t.size > 1 and not (np.diff(slam_t) > 0).all():
        raise InputError("SLAM times must be strictly increasing")


def scan_offsets(vlp_t: np.ndarray, vlp_xy: np.ndarray, slam_t: np.ndarray, slam_xy: np.ndarray,
                 offsets: np.ndarray, max_dt: float = 0.1) -> OffsetScan:
    """Score each candidate offset by the RMS disagreement after the best rigid fit.

    Parameters
    ----------
    vlp_t : ndarray of shape (N,)
        VLP stamps, VLP clock, seconds.
    vlp_xy : ndarray of shape (N, 2)
        VLP positions, world frame, metres.
    slam_t : ndarray of shape (M,)
        SLAM stamps, seconds, strictly increasing.
    slam_xy : ndarray of shape (M, 2)
        SLAM positions, SLAM frame, metres.
    offsets : ndarray of shape (K,)
        Candidate VLP-minus-SLAM offsets, seconds.
    max_dt : float
        Pairing window on each side, seconds (as :func:`~mapcal.keypoints.associate`).

    Returns
    -------
    OffsetScan
    """
    vt, vxy = np.asarray(vlp_t, float), np.asarray(vlp_xy, float)
    st, sxy = np.asarray(slam_t, float), np.asarray(slam_xy, float)
    off = np.asarray(offsets, float).reshape(-1)
    _check(vt, vxy, st, sxy, max_dt)
    rms = np.full(off.size, np.nan)
    count = np.zeros(off.size, dtype=np.int64)
    step = max(1, _CHUNK // max(vt.size, 1))
    for s in range(0, off.size, step):
        k = slice(s, s + step)
        rms[k], count[k], _ = _score_block(vt, vxy, st, sxy, off[k], max_dt)
    enough = (count >= MIN_PAIRS) & (count >= 0.5 * count.max(initial=0))
    rms[~enough] = np.nan
    return OffsetScan(off, rms, count)


def _score_block(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                 off: np.ndarray, max_dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RMS after the rigid fit, pair count and residual vectors (K, N, 2) for offsets ``off``."""
    tq = vt[None, :] - off[:, None]                                   # (K, N) SLAM-clock times
    hi = np.searchsorted(st, tq, side="left")
    lo = hi - 1
    hic, loc = np.clip(hi, 0, st.size - 1), np.clip(lo, 0, st.size - 1)
    eps = max(1e-9, 8.0 * float(np.spacing(np.abs(st).max())))
    exact = (hi < st.size) & (np.abs(st[hic] - tq) <= eps)
    m = exact | ((lo >= 0) & (hi < st.size) & (tq - st[loc] <= max_dt + eps)
                 & (st[hic] - tq <= max_dt + eps))
    span = np.where(hic > loc, st[hic] - st[loc], 1.0)
    w = np.where(exact, 1.0, np.clip((tq - st[loc]) / span, 0.0, 1.0))[..., None]
    b = sxy[loc] + w * (sxy[hic] - sxy[loc])                            # (K, N, 2) SLAM at obs
    mf = m.astype(float)
    n = mf.sum(axis=1)
    nz = np.maximum(n, 1.0)
    mean_a = (mf @ vxy) / nz[:, None]
    mean_b = np.einsum("kn,knd->kd", mf, b) / nz[:, None]
    ac = vxy[None, :, :] - mean_a[:, None, :]
    bc = b - mean_b[:, None, :]
    dot = np.einsum("kn,knd,knd->k", mf, ac, bc)
    crs = np.einsum("kn,kn->k", mf, ac[..., 0] * bc[..., 1] - ac[..., 1] * bc[..., 0])
    theta = np.arctan2(crs, dot)                                       # world -> SLAM rotation
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    rot = np.stack([c * ac[..., 0] - s * ac[..., 1], s * ac[..., 0] + c * ac[..., 1]], axis=-1)
    resid = np.where(m[..., None], bc - rot, 0.0)
    j = np.einsum("knd,knd->k", resid, resid)
    return np.sqrt(j / np.maximum(n - 3.0, 1.0)), n.astype(np.int64), resid


def _speed_rms(vt: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset: float,
               mask: np.ndarray) -> float:
    """RMS SLAM speed (m/s) at the paired observations."""
    if st.size < 2:
        return 0.0
    v = np.hypot(*(np.diff(sxy, axis=0) / np.diff(st)[:, None]).T)
    k = np.clip(np.searchsorted(st, vt - offset) - 1, 0, v.size - 1)
    sel = v[k][mask]
    return float(np.sqrt(np.mean(sel ** 2))) if sel.size else 0.0


def _spans(vt: np.ndarray, st: np.ndarray) -> str:
    return (f"VLP times {vt.min():.3f}...{vt.max():.3f} s, SLAM times "
            f"{st.min():.3f}...{st.max():.3f} s")


def coarse_step(slam_t: np.ndarray) -> float:
    """Scan step: the SLAM sample period (median), between 0.005 and 0.05 s."""
    st = np.asarray(slam_t, float)
    period = float(np.median(np.diff(st))) if st.size > 1 else 0.05
    return float(min(max(period, 0.005), 0.05))


def estimate_time_offset(vlp_t: np.ndarray, vlp_xy: np.ndarray, slam_t: np.ndarray,
                         slam_xy: np.ndarray, max_offset: float = 5.0,
                         max_dt: float = 0.1) -> OffsetEstimate:
    """Estimate the VLP-minus-SLAM clock offset over ±``max_offset`` seconds (``--time-offset auto``).

    Parameters
    ----------
    vlp_t, vlp_xy, slam_t, slam_xy :
        As :func:`scan_offsets`.
    max_offset : float
        Half-width of the search, seconds (> 0).
    max_dt : float
        Pairing window, seconds.

    Returns
    -------
    OffsetEstimate

    Raises
    ------
    AssociationError
        No candidate pairs :data:`MIN_PAIRS` observations (both time spans given).
    CalibrationError
        The drive does not determine the offset: the robot stood still, the
        best offset lies at the edge of the search, or the score is too flat.

    Examples
    --------
    >>> t = np.arange(0.0, 60.0, 0.05)
    >>> path = np.column_stack([np.cos(t / 5), np.sin(t / 3)])
    >>> est = estimate_time_offset(t[::2] + 0.7, path[::2], t, path)
    >>> round(est.offset_s, 3)
    0.7
    >>> estimate_time_offset(t[::2], np.zeros((600, 2)), t, np.zeros((1200, 2)))
    Traceback (most recent call last):
    ...
    mapcal.errors.CalibrationError: the robot hardly moved while the VLP observed ...
    """
    if not (math.isfinite(max_offset) and max_offset > 0):
        raise InputError(f"--max-offset must be a number of seconds > 0, got {max_offset}")
    vt, vxy = np.asarray(vlp_t, float), np.asarray(vlp_xy, float)
    st, sxy = np.asarray(slam_t, float), np.asarray(slam_xy, float)
    _check(vt, vxy, st, sxy, max_dt)
    order = np.argsort(vt, kind="stable")          # passes are found along the VLP time
    vt, vxy = vt[order], vxy[order]
    h = coarse_step(st)
    n_steps = int(math.ceil(max_offset / h))
    coarse = scan_offsets(vt, vxy, st, sxy, np.linspace(-n_steps * h, n_steps * h, 2 * n_steps + 1),
                          max_dt)
    if not np.isfinite(coarse.rms_m).any():
        raise AssociationError(
            f"no clock offset within ±{max_offset:g} s pairs {MIN_PAIRS} VLP observations with "
            f"SLAM poses (--max-dt {max_dt:g} s): {_spans(vt, st)}; the streams do not overlap "
            "in time - check that both come from the same drive, or widen --max-offset")
    k = coarse.best()
    # the robot's motion at the observations decides whether the offset is observable at all
    rms0, n0, _ = _score_block(vt, vxy, st, sxy, coarse.offsets[k:k + 1], max_dt)
    mask = _pair_mask(vt, st, float(coarse.offsets[k]), max_dt)
    speed = _speed_rms(vt, st, sxy, float(coarse.offsets[k]), mask)
    if speed < MIN_SPEED:
        raise CalibrationError(
            f"the robot hardly moved while the VLP observed (RMS speed {speed:.3f} m/s at the "
            f"{int(n0[0])} paired observations): the drive does not determine the clock offset; "
            "give it with --time-offset S (VLP clock minus SLAM clock), or record a drive under "
            "the lights")
    finite = np.flatnonzero(np.isfinite(coarse.rms_m))
    if k <= finite.min() + 1 or k >= finite.max() - 1:
        raise CalibrationError(
            f"the streams agree best at the edge of the search (offset {coarse.offsets[k]:+.2f} s "
            f"of ±{max_offset:g} s, RMS {coarse.rms_m[k]:.3f} m): the offset is not determined "
            "inside it; widen --max-offset or give --time-offset S")
    limit = max(REFINE_PERIODS * h, REFINE_MIN_S)
    fit = _refine(vt, vxy, st, sxy, float(coarse.offsets[k]), max_dt, limit)
    sigma = fit.sigma_s
    if math.isfinite(sigma):
        sigma = max(sigma, _jackknife_sigma(vt, vxy, st, sxy, fit, max_dt, limit))
    if not sigma <= MAX_SIGMA:
        shown = f"±{sigma:.2f} s" if math.isfinite(sigma) else "no minimum"
        raise CalibrationError(
            f"the VLP/SLAM agreement hardly changes with the clock offset ({shown} around "
            f"{fit.offset_s:+.3f} s, RMS speed {speed:.3f} m/s): the drive does not determine it; "
            "give --time-offset S")
    rms, n, _ = _score_block(vt, vxy, st, sxy, np.array([fit.offset_s]), max_dt)
    return OffsetEstimate(offset_s=float(fit.offset_s), sigma_s=float(sigma), rms_m=float(rms[0]),
                          n_paired=int(n[0]), speed_rms=speed, step_s=h)


@dataclass(frozen=True)
class _Refined:
    """Result of :func:`_refine`: the offset, its curvature sigma and the drift model used."""

    offset_s: float
    sigma_s: float
    theta: float          # world -> SLAM rotation, rad
    lam: float            # noise variance / per-pass drift variance (random-effects weight)


def _interp(st: np.ndarray, sxy: np.ndarray, tq: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(tq, st, sxy[:, 0]), np.interp(tq, st, sxy[:, 1])])


def _passes(t: np.ndarray) -> np.ndarray:
    """Pass index (0, 1, ...) of each VLP time (sorted): a new pass after a gap > PASS_GAP_S,
    and every PASS_MAX_S seconds within a longer stretch."""
    if t.size == 0:
        return np.zeros(0, dtype=np.int64)
    stretch = np.concatenate([[0], np.cumsum(np.diff(t) > PASS_GAP_S)])
    first = t[np.concatenate([[0], np.flatnonzero(np.diff(stretch)) + 1])][stretch]
    chunk = np.floor((t - first) / PASS_MAX_S).astype(np.int64)
    key = stretch * (int(chunk.max()) + 1) + chunk
    return np.unique(key, return_inverse=True)[1].astype(np.int64)


def _group_mean(x: np.ndarray, g: np.ndarray, ng: int) -> np.ndarray:
    """Per-pass mean of rows of ``x`` (N, D) -> (ng, D)."""
    cnt = np.maximum(np.bincount(g, minlength=ng), 1)
    return np.stack([np.bincount(g, x[:, j], minlength=ng) for j in range(x.shape[1])], 1) / cnt[:, None]


def _gn_step(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset: float,
             theta: float, max_dt: float, lam: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One Gauss-Newton step for (rotation, translation, offset) with per-pass random translations.

    The model: SLAM(t_vlp - offset) = R(theta) VLP + t + c_pass + noise, with
    c_pass ~ N(0, noise variance / lam) per axis (SLAM drift, nearly constant
    during one pass under a light). Eliminating c_pass turns the generalised
    least squares into ordinary least squares on partially centred rows:
    x_i - alpha_pass * mean_pass(x), alpha = 1 - sqrt(lam / (n_pass + lam)).
    lam = inf is the plain rigid fit. Returns the step (dtheta, dtx, dty,
    doffset), the transformed residuals, the transformed Jacobian, the pass
    index of each paired observation and the raw residuals.
    """
    m = _pair_mask(vt, st, offset, max_dt)
    tq = vt[m] - offset
    b = _interp(st, sxy, tq)
    half = VELOCITY_HALF_S
    vel = (_interp(st, sxy, tq + half) - _interp(st, sxy, tq - half)) / (2 * half)
    c, s = math.cos(theta), math.sin(theta)
    ra = vxy[m] @ np.array([[c, s], [-s, c]])
    n = ra.shape[0]
    raw = b - ra
    cols = np.stack([np.column_stack([-ra[:, 1], ra[:, 0]]), np.tile([1.0, 0.0], (n, 1)),
                     np.tile([0.0, 1.0], (n, 1)), vel], axis=0)           # (4, n, 2)
    g = _passes(vt[m])
    ng = int(g.max()) + 1 if n else 0
    if math.isfinite(lam) and n:
        cnt = np.bincount(g, minlength=ng).astype(float)
        alpha = (1.0 - np.sqrt(lam / (cnt + lam)))[g][:, None]
        r = raw - alpha * _group_mean(raw, g, ng)[g]
        cols = np.stack([x - alpha * _group_mean(x, g, ng)[g] for x in cols], axis=0)
    else:
        r = raw
    jac = cols.reshape(4, -1).T                                         # (2n, 4)
    step = np.linalg.lstsq(jac, r.reshape(-1), rcond=None)[0]
    return step, r.reshape(-1) - jac @ step, jac, g, raw


def _refine(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset0: float,
            max_dt: float, limit: float, lam: float | None = None) -> _Refined:
    """Continuous refinement of the offset from a coarse one (Gauss-Newton, below the sample period).

    First the rigid fit of the whole drive with the offset free; then the SLAM
    drift is modelled as a random translation per pass under a light (its
    variance estimated from the per-pass mean residuals: the part of the drift
    that a time shift could mimic during a pass) and the offset refined by
    generalised least squares (:func:`_gn_step`). A given ``lam`` (the
    jackknife's) skips the first stage and fixes the drift weight. The
    1-sigma is the Gauss-Newton covariance with the observation count reduced
    by the residuals' correlation in time; inf when the offset moves more than
    ``limit`` seconds from ``offset0`` (no clear minimum) or the normal
    equations are singular.
    """
    offset, theta = offset0, _procrustes_theta(vt, vxy, st, sxy, offset0, max_dt)
    if lam is None:
        offset, theta = _iterate(vt, vxy, st, sxy, offset, theta, max_dt, math.inf, limit)
        if not abs(offset - offset0) <= limit:
            return _Refined(offset, math.inf, theta, math.inf)
        lam = _drift_weight(vt, vxy, st, sxy, offset, theta, max_dt)
    if math.isfinite(lam):
        offset, theta = _iterate(vt, vxy, st, sxy, offset, theta, max_dt, lam, limit)
    if not abs(offset - offset0) <= limit:
        return _Refined(offset, math.inf, theta, lam)
    _, r, jac, g, _ = _gn_step(vt, vxy, st, sxy, offset, theta, max_dt, lam)
    n_passes = int(g.max()) + 1 if g.size and math.isfinite(lam) else 0
    s2 = float(r @ r) / max(r.size - 4 - 2 * n_passes, 1)
    normal = jac.T @ jac
    if r.size < 8 or np.linalg.cond(normal) > 1e12:
        return _Refined(offset, math.inf, theta, lam)
    var = float(np.linalg.inv(normal)[3, 3]) * s2
    n_obs = r.size // 2
    n_eff = _effective_count(r.reshape(-1, 2), np.ones(n_obs, bool))
    return _Refined(offset, math.sqrt(max(var, 0.0) * n_obs / n_eff), theta, lam)


def _iterate(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset: float,
             theta: float, max_dt: float, lam: float, limit: float) -> tuple[float, float]:
    """Gauss-Newton iterations of :func:`_gn_step` until the offset moves < 0.1 µs (or leaves
    ±``limit`` s of where it started)."""
    start = offset
    for _ in range(GN_ITERATIONS):
        step = _gn_step(vt, vxy, st, sxy, offset, theta, max_dt, lam)[0]
        theta, offset = theta + float(step[0]), offset + float(step[3])
        if not abs(offset - start) <= limit or abs(step[3]) < 1e-7:
            break
    return offset, theta


def _procrustes_theta(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                      offset: float, max_dt: float) -> float:
    """World -> SLAM rotation of the best rigid fit at ``offset`` (rad)."""
    m = _pair_mask(vt, st, offset, max_dt)
    a = vxy[m] - vxy[m].mean(axis=0)
    b = _interp(st, sxy, vt[m] - offset)
    b = b - b.mean(axis=0)
    return math.atan2(float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()), float((a * b).sum()))


def _drift_weight(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                  offset: float, theta: float, max_dt: float) -> float:
    """Noise variance over per-pass drift variance (moment estimates from the rigid-fit residuals)."""
    step, r, jac, g, raw = _gn_step(vt, vxy, st, sxy, offset, theta, max_dt, math.inf)
    res = r.reshape(-1, 2)
    ng = int(g.max()) + 1 if g.size else 0
    if ng < 2:
        return math.inf
    cnt = np.bincount(g, minlength=ng).astype(float)
    mean = _group_mean(res, g, ng)
    s2 = float(((res - mean[g]) ** 2).sum()) / max(2 * (res.shape[0] - ng), 1)
    sc2 = float(((mean ** 2).sum(axis=1) / 2 - s2 / cnt).mean())
    return s2 / sc2 if sc2 > 0 else math.inf


def _jackknife_sigma(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                     fit: _Refined, max_dt: float, limit: float) -> float:
    """Delete-a-block jackknife of the refined offset over JACKKNIFE_BLOCKS stretches of the drive.

    Errors that persist over a stretch (SLAM drift while the robot passes a
    light) that the drift model underrates are missed by the curvature
    formula; dropping one stretch at a time shows them. The drift weight of
    the whole drive is kept.
    """
    order = np.argsort(vt, kind="stable")
    est = []
    for b in np.array_split(order, JACKKNIFE_BLOCKS):
        keep = np.ones(vt.size, bool)
        keep[b] = False
        if keep.sum() < MIN_PAIRS:
            return math.inf
        part = _refine(vt[keep], vxy[keep], st, sxy, fit.offset_s, max_dt, limit, lam=fit.lam)
        if not math.isfinite(part.sigma_s):
            return math.inf
        est.append(part.offset_s)
    e = np.asarray(est)
    return float(math.sqrt((e.size - 1) / e.size * float(((e - e.mean()) ** 2).sum())))


def _pair_mask(vt: np.ndarray, st: np.ndarray, offset: float, max_dt: float) -> np.ndarray:
    tq = vt - offset
    hi = np.searchsorted(st, tq, side="left")
    lo = hi - 1
    hic, loc = np.clip(hi, 0, st.size - 1), np.clip(lo, 0, st.size - 1)
    exact = (hi < st.size) & (np.abs(st[hic] - tq) <= 1e-6)
    return exact | ((lo >= 0) & (hi < st.size) & (tq - st[loc] <= max_dt + 1e-6)
                    & (st[hic] - tq <= max_dt + 1e-6))


def _effective_count(resid: np.ndarray, mask: np.ndarray) -> float:
    """Paired observations reduced by the lag-1 autocorrelation of the residuals (AR(1))."""
    r = resid[mask]
    n = r.shape[0]
    if n < 3:
        return float(max(n, 1))
    c = r - r.mean(axis=0)
    den = float((c * c).sum())
    rho = float((c[1:] * c[:-1]).sum() / den) if den > 0 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    return max(1.0, n * (1 - rho) / (1 + rho))


@dataclass(frozen=True)
class TimingDiagnosis:
    """Answer of :func:`diagnose_disagreement`.

    Attributes
    ----------
    better_offset_s : float or None
        An offset that fits clearly better than the one used (None: timing is not the cause).
    message : str
        One sentence for warnings.
    """

    better_offset_s: float | None
    message: str


def diagnose_disagreement(vlp_t: np.ndarray, vlp_xy: np.ndarray, slam_t: np.ndarray,
                          slam_xy: np.ndarray, offset: float, max_offset: float = 5.0,
                          max_dt: float = 0.1) -> TimingDiagnosis:
    """Whether the VLP/SLAM disagreement comes from the clock.

    Scans ``offset ± max_offset``; names the offset that fits clearly better
    (RMS under 60 % of the current one and more than 1.5 scan steps away), or
    says that timing is not the cause (and why, when the robot hardly moved).
    """
    vt, vxy = np.asarray(vlp_t, float), np.asarray(vlp_xy, float)
    st, sxy = np.asarray(slam_t, float), np.asarray(slam_xy, float)
    h = coarse_step(st)
    n_steps = math.ceil(max_offset / h)
    cand = offset + np.linspace(-n_steps * h, n_steps * h, 2 * n_steps + 1)
    scan = scan_offsets(vt, vxy, st, sxy, cand, max_dt)
    if not np.isfinite(scan.rms_m).any():
        return TimingDiagnosis(None, "timing could not be checked: too few observations pair "
                                     "with SLAM poses")
    now, _, _ = _score_block(vt, vxy, st, sxy, np.array([offset]), max_dt)
    k = scan.best()
    best, rms_best, rms_now = float(scan.offsets[k]), float(scan.rms_m[k]), float(now[0])
    if rms_best < 0.6 * rms_now and abs(best - offset) > 1.5 * h:
        return TimingDiagnosis(best, (
            f"another clock offset fits clearly better: --time-offset {best:.2f} s gives "
            f"{rms_best:.3f} m RMS against {rms_now:.3f} m at {offset:g} s; pass it or "
            "--time-offset auto"))
    speed = _speed_rms(vt, st, sxy, offset, _pair_mask(vt, st, offset, max_dt))
    still = (f"; the robot hardly moved while the VLP observed (RMS speed {speed:.3f} m/s), so no "
             "clock offset could change the agreement") if speed < MIN_SPEED else ""
    return TimingDiagnosis(None, (
        f"timing is not the cause: no clock offset within ±{max_offset:g} s of {offset:g} s fits "
        f"clearly better (best {best:+.2f} s: {rms_best:.3f} m RMS against {rms_now:.3f} m)"
        f"{still}; check the landmarks' world coordinates and the VLP frame"))
