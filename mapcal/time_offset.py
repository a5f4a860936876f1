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
constant during one pass under a light looks like a time shift there (it
biases a plain rigid fit by a few hundredths of a second on the synthetic
drives), so the refinement models it as a smooth random function of time:
per axis a Gaussian process (squared-exponential covariance, amplitude and
length scale) plus white noise, the rotation, translation and offset as
fixed effects, solved by generalised least squares (:func:`_gls`). The
amplitude and the noise come from the restricted maximum likelihood of the
rigid-fit residuals (:func:`_fit_drift`) for each length scale of
:data:`DRIFT_LENGTHS_S` (20-160 s: slower than a pass, as SLAM drift is; a
drift as fast as a pass would be indistinguishable from a time shift), and
the length scales are averaged with the weights of their likelihoods (the
residuals hardly fix the length). The covariance is dense per stretch of
:data:`GP_BLOCK` observations (exact below that; a longer drive is cut into
consecutive stretches, correlation between them ignored), so memory and time
stay bounded. The uncertainty is the larger of the averaged generalised least
squares sigma (within plus between the length scales) and a delete-a-block
jackknife over ten stretches of the drive. Even with the drift modelled,
the drift and the VLP noise leave about 0.01-0.02 s (1 sigma) on the
synthetic drives (benchmarks/time_offset.py), so single errors beyond
0.02 s remain. It refuses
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
from scipy.linalg import cho_factor, solve_triangular
from scipy.optimize import minimize_scalar

from mapcal.errors import AssociationError, CalibrationError, InputError

#: Fewest paired observations a candidate offset must have to be scored.
MIN_PAIRS = 10
#: RMS robot speed at the observations (m/s) below which the drive is "stationary".
MIN_SPEED = 0.01
#: Half-width (s) of the window whose SLAM displacement gives the robot's speed at an
#: observation (:func:`_speed_rms`; longer than a few SLAM periods, so that position noise
#: counts little, and shorter than a pass under a light).
MOTION_HALF_S = 0.5
#: A step between SLAM stamps longer than this many median periods is a gap in the stream.
GAP_PERIODS = 4.0
#: Largest uncertainty (s, 1 sigma) of an estimate that is still reported.
MAX_SIGMA = 0.25
#: The refinement may move at most ±max(REFINE_PERIODS SLAM periods, REFINE_MIN_S) seconds
#: from the scan's best candidate (farther: the score has no clear minimum there).
REFINE_PERIODS = 6
REFINE_MIN_S = 0.3
#: Stretches of the drive left out one at a time for the jackknife uncertainty.
JACKKNIFE_BLOCKS = 10
#: Length scales (s) of the SLAM drift model averaged over: drift slower than a pass under a
#: light (a few seconds), as SLAM drift is; a faster one would be a time shift there.
DRIFT_LENGTHS_S = (20.0, 28.3, 40.0, 56.6, 80.0, 113.1, 160.0)
#: Bounds of drift variance / noise variance the likelihood may choose.
DRIFT_RATIO = (1e-6, 1e4)
#: Observations per dense covariance block (memory ~ GP_BLOCK² · 8 bytes, time ~ GP_BLOCK³ per
#: block): longer drives are cut into consecutive stretches, correlated within only.
GP_BLOCK = 1000
#: Most VLP fixes the refinement uses: a longer drive is refined on every k-th fix (a
#: 20 000-fix drive then takes seconds instead of half a minute, with an uncertainty of a
#: few milliseconds).
REFINE_MAX_FIXES = 4000
#: SLAM velocity (for the Gauss-Newton offset derivative) by central difference over ±this (s).
VELOCITY_HALF_S = 0.2
#: Gauss-Newton iterations per stage.
GN_ITERATIONS = 20
_CHUNK = 2_000_000   # candidates x observations per vectorised block
#: Most candidate offsets x VLP observations a scan evaluates (0.3-0.5 µs each: about 10 s).
MAX_SCAN_PAIRS = 25_000_000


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
    if vlp_t.size == 0 or slam_t.size == 0:
        raise AssociationError(f"no {'VLP observations' if vlp_t.size == 0 else 'SLAM poses'}: "
                               "the clock offset needs both streams")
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
    """RMS robot speed (m/s) at the paired observations, net of SLAM's position noise.

    The speed at an observation is the SLAM displacement over ±:data:`MOTION_HALF_S`
    around it, counted only where both ends lie in one stretch of SLAM poses (no gap of
    more than :data:`GAP_PERIODS` sample periods between them: interpolating across a gap
    would read the drive between two stops as motion at both). Position noise of σ per
    axis alone gives such displacements an RMS of 2 σ / (2 MOTION_HALF_S); σ is measured
    from the poses' second differences (robust, per stretch), and that share is taken
    out, so a robot standing still under noisy SLAM reads about 0 m/s.
    """
    if st.size < 3 or not mask.any():
        return 0.0
    dt = np.diff(st)
    gap = GAP_PERIODS * float(np.median(dt))
    stretch = np.concatenate([[0], np.cumsum(dt > gap)])       # stretch of each pose
    tq = vt[mask] - offset
    lo, hi = tq - MOTION_HALF_S, tq + MOTION_HALF_S
    inside = (lo >= st[0]) & (hi <= st[-1])
    # the poses around each end, and whether all four are one stretch
    a = np.clip(np.searchsorted(st, lo, side="right") - 1, 0, st.size - 2)
    b = np.clip(np.searchsorted(st, hi, side="left"), 1, st.size - 1)
    same = inside & (stretch[a] == stretch[a + 1]) & (stretch[b - 1] == stretch[b]) \
        & (stretch[a] == stretch[b])
    if not same.any():
        return 0.0
    disp = _interp(st, sxy, hi[same]) - _interp(st, sxy, lo[same])
    speed2 = float(np.mean(np.sum(disp ** 2, axis=1))) / (2.0 * MOTION_HALF_S) ** 2
    # second differences within a stretch: 6 σ² per axis for white noise (motion adds ~a dt²)
    inner = (stretch[:-2] == stretch[1:-1]) & (stretch[1:-1] == stretch[2:])
    d2 = (sxy[2:] - 2.0 * sxy[1:-1] + sxy[:-2])[inner]
    sigma = float(np.median(np.abs(d2)) / 0.6745 / math.sqrt(6.0)) if d2.size else 0.0
    noise2 = (2.0 * sigma / (2.0 * MOTION_HALF_S)) ** 2
    return math.sqrt(max(speed2 - noise2, 0.0))


def _spans(vt: np.ndarray, st: np.ndarray) -> str:
    return (f"VLP times {vt.min():.3f}...{vt.max():.3f} s, SLAM times "
            f"{st.min():.3f}...{st.max():.3f} s")


def coarse_step(slam_t: np.ndarray) -> float:
    """Scan step: the SLAM sample period (median), between 0.005 and 0.05 s."""
    st = np.asarray(slam_t, float)
    period = float(np.median(np.diff(st))) if st.size > 1 else 0.05
    return float(min(max(period, 0.005), 0.05))


def candidate_offsets(vlp_t: np.ndarray, slam_t: np.ndarray, centre: float, max_offset: float,
                      step: float, max_dt: float) -> np.ndarray:
    """Candidate offsets ``centre + k step`` within ``±max_offset`` at which the streams overlap.

    Only offsets that put some VLP time (minus the offset) within the SLAM time
    span (widened by ``max_dt``) can pair anything, so the scan is limited to
    them: a search of ±1e9 s (a VLP on wall-clock time against SLAM on sim time)
    costs what the drive's own length does. The grid keeps at least one step
    each side. Empty when the streams overlap at no candidate.

    Raises
    ------
    CalibrationError
        When the candidates times the VLP observations exceed
        :data:`MAX_SCAN_PAIRS` (a long drive searched at a fine SLAM period).
    """
    n_steps = _half_steps(max_offset, step)
    lo = float(vlp_t.min() - slam_t.max()) - max_dt
    hi = float(vlp_t.max() - slam_t.min()) + max_dt
    k_lo = max(-n_steps, int(math.ceil((lo - centre) / step)))
    k_hi = min(n_steps, int(math.floor((hi - centre) / step)))
    if k_hi < k_lo:
        return np.zeros(0)
    count = k_hi - k_lo + 1
    if count * vlp_t.size > MAX_SCAN_PAIRS:
        raise CalibrationError(
            f"searching the clock offset over {count} candidates ({step:g} s apart, where the "
            f"streams overlap within ±{max_offset:g} s) for {vlp_t.size} VLP observations is too "
            f"much work: narrow --max-offset around a rough offset (the streams overlap from "
            f"{lo:+.1f} to {hi:+.1f} s)")
    return centre + step * np.arange(k_lo, k_hi + 1, dtype=float)


def search_half_width(max_offset: float, step: float) -> float:
    """Half-width (s) of the grid :func:`candidate_offsets` searches (whole steps, at least one)."""
    return _half_steps(max_offset, step) * step


def _half_steps(max_offset: float, step: float) -> int:
    """Whole scan steps within ``max_offset`` (at least one)."""
    return max(1, int(math.floor(max_offset / step + 1e-9)))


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
    # positions about their means: the rotation's column of the Gauss-Newton Jacobian is
    # R VLP, badly conditioned against the translation's far from the origin (world frames
    # kilometres away); the rigid fit, and so the offset, do not change
    vxy = vxy - vxy.mean(axis=0)
    sxy = sxy - sxy.mean(axis=0)
    h = coarse_step(st)
    width = search_half_width(max_offset, h)
    offsets = candidate_offsets(vt, st, 0.0, max_offset, h, max_dt)
    coarse = scan_offsets(vt, vxy, st, sxy, offsets, max_dt)
    if not np.isfinite(coarse.rms_m).any():
        period = float(np.median(np.diff(st))) if st.size > 1 else math.inf
        if offsets.size and period > 2.0 * max_dt:
            raise AssociationError(
                f"no clock offset within ±{width:.4g} s pairs {MIN_PAIRS} VLP observations with "
                f"SLAM poses: SLAM samples are {period:.3g} s apart (median), farther than twice "
                f"--max-dt {max_dt:g} s; raise --max-dt")
        raise AssociationError(
            f"no clock offset within ±{width:.4g} s pairs {MIN_PAIRS} VLP observations with "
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
        first, last = float(coarse.offsets[finite.min()]), float(coarse.offsets[finite.max()])
        if (k <= finite.min() + 1 and finite.min() > 0) \
                or (k >= finite.max() - 1 and finite.max() < coarse.offsets.size - 1):
            # the edge of where the streams pair, not of the search: more width cannot help
            raise CalibrationError(
                f"the streams agree best at offset {coarse.offsets[k]:+.2f} s (RMS "
                f"{coarse.rms_m[k]:.3f} m), at the edge of the offsets at which most observations "
                f"pair with SLAM poses ({first:+.2f} to {last:+.2f} s): the offset is not "
                "determined; give --time-offset S")
        raise CalibrationError(
            f"the streams agree best at the edge of the search (offset {coarse.offsets[k]:+.2f} s "
            f"of ±{width:.4g} s, RMS {coarse.rms_m[k]:.3f} m): the offset is not determined "
            "inside it; widen --max-offset or give --time-offset S")
    limit = max(REFINE_PERIODS * h, REFINE_MIN_S)
    # a long drive is refined on an even subsample (the coarse scan above used every fix): the
    # dense drift covariance makes the refinement cost grow with the drive, while its
    # uncertainty, computed from the subsample and so honest, is already far below the SLAM
    # sample period there
    every = max(1, math.ceil(vt.size / REFINE_MAX_FIXES))
    rt, rxy = vt[::every], vxy[::every]
    fit = _refine(rt, rxy, st, sxy, float(coarse.offsets[k]), max_dt, limit)
    sigma = fit.sigma_s
    if math.isfinite(sigma):
        sigma = max(sigma, _jackknife_sigma(rt, rxy, st, sxy, fit, max_dt, limit))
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
    """Result of :func:`_refine`: the offset, its sigma and the drift model used."""

    offset_s: float
    sigma_s: float
    theta: float          # world -> SLAM rotation, rad
    drift: _Drift | None  # the drift model of the largest weight (None: none fitted)


@dataclass(frozen=True)
class _Drift:
    """SLAM drift as a Gaussian process in time, per axis, plus white noise.

    Covariance of the residuals of one axis: ``amp² exp(-(t - t')² / (2 length²)) +
    noise² δ(t, t')``; the two axes independent with the same covariance.
    """

    amp_m: float
    length_s: float
    noise_m: float


def _interp(st: np.ndarray, sxy: np.ndarray, tq: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(tq, st, sxy[:, 0]), np.interp(tq, st, sxy[:, 1])])


def _design(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset: float,
            theta: float, max_dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linearised model at (offset, theta): times (n,), residuals (n, 2), Jacobian (4, n, 2).

    The model: SLAM(t_vlp - offset) = R(theta) VLP + t + drift(t_vlp) + noise.
    The residual is SLAM - R VLP (metres, SLAM frame); the Jacobian columns
    are the derivatives by (theta, t_x, t_y, offset) of R VLP + t + the SLAM
    displacement a clock error makes (the SLAM velocity times it, by central
    difference over ±VELOCITY_HALF_S). Only the paired observations enter.
    """
    m = _pair_mask(vt, st, offset, max_dt)
    tq = vt[m] - offset
    b = _interp(st, sxy, tq)
    half = VELOCITY_HALF_S
    vel = (_interp(st, sxy, tq + half) - _interp(st, sxy, tq - half)) / (2 * half)
    c, s = math.cos(theta), math.sin(theta)
    ra = vxy[m] @ np.array([[c, s], [-s, c]])
    n = ra.shape[0]
    cols = np.stack([np.column_stack([-ra[:, 1], ra[:, 0]]), np.tile([1.0, 0.0], (n, 1)),
                     np.tile([0.0, 1.0], (n, 1)), vel], axis=0)
    return vt[m], b - ra, cols


def _blocks(n: int) -> list[slice]:
    """Consecutive stretches of at most GP_BLOCK observations (dense covariance per stretch)."""
    nb = max(1, math.ceil(n / GP_BLOCK))
    edges = [round(i * n / nb) for i in range(nb + 1)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _correlation(t: np.ndarray, length: float) -> np.ndarray:
    d = (t[:, None] - t[None, :]) / length
    return np.exp(-0.5 * d * d)


def _factors(t: np.ndarray, drift: _Drift) -> list[np.ndarray]:
    """Lower Cholesky factor of the covariance of each stretch of :func:`_blocks`."""
    out = []
    for b in _blocks(t.size):
        cov = drift.amp_m ** 2 * _correlation(t[b], drift.length_s)
        cov[np.diag_indices_from(cov)] += drift.noise_m ** 2
        out.append(cho_factor(cov, lower=True)[0])
    return out


def _whiten(t: np.ndarray, raw: np.ndarray, cols: np.ndarray,
            factors: list[np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (2n,) and Jacobian (2n, 4) premultiplied by L⁻¹, ``L Lᵀ`` the covariance.

    The covariance is dense within a stretch of :func:`_blocks` and zero
    between stretches (exact below GP_BLOCK observations); ``factors`` (of
    :func:`_factors`) None is the identity (ordinary least squares).
    """
    if factors is None:
        return raw.reshape(-1), cols.reshape(cols.shape[0], -1).T
    k = cols.shape[0]
    rw, cw = np.empty_like(raw), np.empty_like(cols)
    for b, low in zip(_blocks(t.size), factors, strict=True):
        nb = b.stop - b.start
        rw[b] = solve_triangular(low, raw[b], lower=True)
        flat = cols[:, b].transpose(1, 0, 2).reshape(nb, 2 * k)
        cw[:, b] = solve_triangular(low, flat, lower=True).reshape(nb, k, 2).transpose(1, 0, 2)
    return rw.reshape(-1), cw.reshape(k, -1).T


def _fit_drift(t: np.ndarray, raw: np.ndarray, cols: np.ndarray,
               length: float) -> tuple[float, _Drift]:
    """Drift amplitude and noise for one length scale by restricted maximum likelihood.

    REML of the residuals with (theta, t_x, t_y, offset) as fixed effects: the
    drift variance is not inflated by a timing error. Per stretch the
    correlation matrix is diagonalised once, so each likelihood evaluation is
    O(n); the refinement's subsample (REFINE_MAX_FIXES) bounds the stretches to
    four. Returns the negative log-likelihood at the optimum (comparable across
    length scales on the same data) and the model.
    """
    lam, qr, qx = [], [], []
    for b in _blocks(t.size):
        ev, q = np.linalg.eigh(_correlation(t[b], length))
        lam.append(np.maximum(ev, 0.0))
        qr.append(q.T @ raw[b])
        qx.append(np.einsum("nm,knd->kmd", q, cols[:, b]))
    ev, qr_, qx_ = np.concatenate(lam), np.concatenate(qr), np.concatenate(qx, axis=1)

    n_dof = 2 * ev.size - qx_.shape[0]

    def nll(log_ratio: float) -> tuple[float, float]:
        """Noise-profiled REML criterion and noise variance at amp² / noise² = exp(log_ratio)."""
        u = 1.0 / (math.exp(log_ratio) * ev + 1.0)
        normal = np.einsum("m,kmd,lmd->kl", u, qx_, qx_)
        rhs = np.einsum("m,kmd,md->k", u, qx_, qr_)
        sign, logdet = np.linalg.slogdet(normal)
        if sign <= 0:
            return math.inf, math.nan
        quad = float(np.einsum("m,md,md->", u, qr_, qr_) - rhs @ np.linalg.solve(normal, rhs))
        if not quad > 0:
            return math.inf, math.nan
        s2 = quad / n_dof
        return 0.5 * (-2.0 * float(np.log(u).sum()) + n_dof * math.log(s2) + logdet + n_dof), s2

    lo, hi = (math.log(r) for r in DRIFT_RATIO)
    grid = np.linspace(lo, hi, 25)
    k = int(np.argmin([nll(float(g))[0] for g in grid]))
    with np.errstate(invalid="ignore", over="ignore"):   # a criterion of inf where degenerate
        best = minimize_scalar(lambda g: nll(g)[0],
                               bounds=(grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]),
                               method="bounded", options={"xatol": 1e-6})
    f, s2 = nll(float(best.x))
    amp, noise = math.sqrt(math.exp(float(best.x)) * s2), math.sqrt(s2)
    return f, _Drift(amp, float(length), noise)


def _gls(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset: float,
         theta: float, max_dt: float, drift: _Drift | None,
         limit: float) -> tuple[float, float, float]:
    """Gauss-Newton of (theta, translation, offset) in the metric of ``drift`` (None: plain
    least squares) until the offset moves < 0.1 µs or leaves ±``limit`` s of where it started.

    Returns (offset, theta, sigma of the offset); the sigma is inf when the
    offset left ±``limit`` or the normal equations are singular, and is
    scaled by the residuals' chi-square per degree of freedom when above 1.
    """
    start = offset
    t_fac, fac = np.zeros(0), None                  # factors kept while the pairs stay the same

    def whitened() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nonlocal t_fac, fac
        t, raw, cols = _design(vt, vxy, st, sxy, offset, theta, max_dt)
        if drift is not None and not np.array_equal(t, t_fac):
            t_fac, fac = t, _factors(t, drift)
        return (t, *_whiten(t, raw, cols, fac))

    for _ in range(GN_ITERATIONS):
        _, rw, xw = whitened()
        step = np.linalg.lstsq(xw, rw, rcond=None)[0]
        theta, offset = theta + float(step[0]), offset + float(step[3])
        if not abs(offset - start) <= limit:
            return offset, theta, math.inf
        if abs(step[3]) < 1e-7:
            break
    t, rw, xw = whitened()
    normal = xw.T @ xw
    if t.size < 8 or np.linalg.cond(normal) > 1e12:
        return offset, theta, math.inf
    res = rw - xw @ np.linalg.lstsq(xw, rw, rcond=None)[0]
    chi2 = float(res @ res) / max(res.size - 4, 1)
    scale = max(chi2, 1.0) if drift is not None else chi2
    return offset, theta, math.sqrt(max(float(np.linalg.inv(normal)[3, 3]), 0.0) * scale)


def _refine(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray, offset0: float,
            max_dt: float, limit: float, drift: _Drift | None = None) -> _Refined:
    """Continuous refinement of the offset from a coarse one (Gauss-Newton, below the sample period).

    First the rigid fit of the whole drive with the offset free (plain least
    squares); then, for each length scale of DRIFT_LENGTHS_S, the drift
    amplitude and the noise by REML on its residuals (:func:`_fit_drift`) and
    the offset by generalised least squares (:func:`_gls`). The length scales
    are averaged with the weights of their likelihoods (the residuals hardly
    fix the length, and picking one would add its noise): the offset is the
    weighted mean, its variance the weighted mean of the per-length variances
    plus their spread. A given ``drift`` (the jackknife's) skips the first
    stage and the model fitting. The sigma is inf when the offset moves more
    than ``limit`` seconds from ``offset0`` (no clear minimum) or the normal
    equations are singular.
    """
    theta0 = _procrustes_theta(vt, vxy, st, sxy, offset0, max_dt)
    if drift is not None:
        offset, theta, sigma = _gls(vt, vxy, st, sxy, offset0, theta0, max_dt, drift, limit)
        return _Refined(offset, sigma, theta, drift)
    offset, theta, sigma = _gls(vt, vxy, st, sxy, offset0, theta0, max_dt, None, limit)
    if not math.isfinite(sigma):
        return _Refined(offset, math.inf, theta, None)
    t, raw, cols = _design(vt, vxy, st, sxy, offset, theta, max_dt)
    models = [_fit_drift(t, raw, cols, length) for length in DRIFT_LENGTHS_S]
    nll = np.array([f for f, _ in models])
    weight = np.exp(-(nll - nll.min()))
    weight /= weight.sum()
    fits = [_gls(vt, vxy, st, sxy, offset, theta, max_dt, d, limit) for _, d in models]
    off = np.array([f[0] for f in fits])
    sig = np.array([f[2] for f in fits])
    best = int(np.argmax(weight))
    if not np.isfinite(sig).all() or not (np.abs(off - offset0) <= limit).all():
        return _Refined(float(off[best]), math.inf, fits[best][1], models[best][1])
    mean = float(weight @ off)
    var = float(weight @ (sig ** 2 + (off - mean) ** 2))
    return _Refined(mean, math.sqrt(var), fits[best][1], models[best][1])


def _procrustes_theta(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                      offset: float, max_dt: float) -> float:
    """World -> SLAM rotation of the best rigid fit at ``offset`` (rad)."""
    m = _pair_mask(vt, st, offset, max_dt)
    a = vxy[m] - vxy[m].mean(axis=0)
    b = _interp(st, sxy, vt[m] - offset)
    b = b - b.mean(axis=0)
    return math.atan2(float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()), float((a * b).sum()))


def _jackknife_sigma(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                     fit: _Refined, max_dt: float, limit: float) -> float:
    """Delete-a-block jackknife of the refined offset over JACKKNIFE_BLOCKS stretches of the drive.

    Errors that the drift model underrates (drift faster or larger than
    fitted) are missed by the generalised least squares covariance; dropping
    one stretch at a time shows them. The drift model of the largest weight
    is kept fixed.
    """
    if fit.drift is None:
        return math.inf
    order = np.argsort(vt, kind="stable")
    est = []
    for b in np.array_split(order, JACKKNIFE_BLOCKS):
        keep = np.ones(vt.size, bool)
        keep[b] = False
        if keep.sum() < MIN_PAIRS:
            return math.inf
        part = _refine(vt[keep], vxy[keep], st, sxy, fit.offset_s, max_dt, limit, drift=fit.drift)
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
    _check(vt, vxy, st, sxy, max_dt)
    h = coarse_step(st)
    scan = scan_offsets(vt, vxy, st, sxy, candidate_offsets(vt, st, offset, max_offset, h, max_dt),
                        max_dt)
    if not np.isfinite(scan.rms_m).any():
        return TimingDiagnosis(None, "timing could not be checked: too few observations pair "
                                     "with SLAM poses")
    now, _, _ = _score_block(vt, vxy, st, sxy, np.array([offset]), max_dt)
    k = scan.best()
    best, rms_best, rms_now = float(scan.offsets[k]), float(scan.rms_m[k]), float(now[0])
    paired_now = math.isfinite(rms_now) and int(_pair_mask(vt, st, offset, max_dt).sum()) >= MIN_PAIRS
    if (not paired_now or rms_best < 0.6 * rms_now) and abs(best - offset) > 1.5 * h:
        now_text = (f"against {rms_now:.3f} m at {offset:g} s" if paired_now else
                    f"while at {offset:g} s fewer than {MIN_PAIRS} observations pair")
        return TimingDiagnosis(best, (
            f"another clock offset fits clearly better: --time-offset {best:.2f} s gives "
            f"{rms_best:.3f} m RMS {now_text}; pass it or --time-offset auto"))
    speed = _speed_rms(vt, st, sxy, offset, _pair_mask(vt, st, offset, max_dt))
    still = (f"; the robot hardly moved while the VLP observed (RMS speed {speed:.3f} m/s), so no "
             "clock offset could change the agreement") if speed < MIN_SPEED else ""
    return TimingDiagnosis(None, (
        f"timing is not the cause: no clock offset within ±{max_offset:g} s of {offset:g} s fits "
        f"clearly better (best {best:+.2f} s: {rms_best:.3f} m RMS against {rms_now:.3f} m)"
        f"{still}; check the landmarks' world coordinates and the VLP frame"))
