"""The VLP-minus-SLAM clock offset from the streams themselves (DESIGN 4.5, 6.7).

For a candidate offset δ every VLP observation is paired with the SLAM pose
interpolated at ``t_vlp − δ`` (as :func:`mapcal.keypoints.associate` does),
the best rigid transform world -> SLAM is fitted to all pairs of the drive
(closed-form 2-D Procrustes), and the score is the RMS distance left. Only
motion makes the score depend on δ: at the true offset the two streams move
together, at a wrong one they disagree by about speed · error.

:func:`estimate_time_offset` scans ±``max_offset`` at the SLAM sample period
(at most 0.05 s), then refines around the best candidate on a fine grid
that step and takes the vertex of a parabola fitted to the mean-square score
over ±max(6 SLAM periods, 0.3 s) (the score is jagged at the sample period,
as each shift interpolates other samples of the SLAM jitter). The
uncertainty is the larger of the curvature estimate (Gauss-Newton, with the
observation count reduced by the residuals' correlation in time) and a
delete-a-block jackknife over ten stretches of the drive (errors that persist
over a stretch, such as SLAM drift, show only there). It refuses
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
#: The refining parabola is fitted over ±max(FIT_PERIODS SLAM periods, FIT_MIN_S) seconds.
FIT_PERIODS = 6
FIT_MIN_S = 0.3
#: Stretches of the drive left out one at a time for the jackknife uncertainty.
JACKKNIFE_BLOCKS = 10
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
    offset, curvature = float(coarse.offsets[k]), 0.0
    window = max(FIT_PERIODS * h, FIT_MIN_S)
    for _ in range(2):      # fit, then fit again centred on the first vertex
        fine = scan_offsets(vt, vxy, st, sxy, offset + np.linspace(-window, window, 61), max_dt)
        offset, curvature = _parabola_vertex(fine)
    rms, n, resid = _score_block(vt, vxy, st, sxy, np.array([offset]), max_dt)
    n_eff = _effective_count(resid[0], _pair_mask(vt, st, offset, max_dt))
    score_min = float(rms[0] ** 2)
    sigma = math.sqrt(score_min / (n_eff * curvature)) if curvature > 0 else math.inf
    if math.isfinite(sigma):
        sigma = max(sigma, _jackknife_sigma(vt, vxy, st, sxy, offset, window, max_dt))
    if not sigma <= MAX_SIGMA:
        raise CalibrationError(
            f"the VLP/SLAM agreement hardly changes with the clock offset (±{sigma:.2f} s around "
            f"{offset:+.3f} s, RMS speed {speed:.3f} m/s): the drive does not determine it; give "
            "--time-offset S")
    return OffsetEstimate(offset_s=float(offset), sigma_s=float(sigma), rms_m=float(rms[0]),
                          n_paired=int(n[0]), speed_rms=speed, step_s=h)


def _jackknife_sigma(vt: np.ndarray, vxy: np.ndarray, st: np.ndarray, sxy: np.ndarray,
                     offset: float, window: float, max_dt: float) -> float:
    """Delete-a-block jackknife of the refined offset over JACKKNIFE_BLOCKS stretches of the drive.

    Errors that persist over a stretch (SLAM drift while the robot passes a
    light) are missed by the curvature formula; dropping one stretch at a time
    shows them.
    """
    order = np.argsort(vt, kind="stable")
    blocks = np.array_split(order, JACKKNIFE_BLOCKS)
    est = []
    grid = offset + np.linspace(-window, window, 61)
    for b in blocks:
        keep = np.ones(vt.size, bool)
        keep[b] = False
        fine = scan_offsets(vt[keep], vxy[keep], st, sxy, grid, max_dt)
        if not np.isfinite(fine.rms_m).any():
            return math.inf
        est.append(_parabola_vertex(fine)[0])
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


def _parabola_vertex(fine: OffsetScan) -> tuple[float, float]:
    """Vertex (s) and second derivative (m²/s²) of a parabola fitted to the mean-square score.

    The score is jagged at the scale of the SLAM sample period (each shift
    interpolates other samples of the SLAM jitter), so the parabola is fitted
    over the whole window, not three points.
    """
    ok = np.isfinite(fine.rms_m)
    if ok.sum() < 5:
        return float(fine.offsets[fine.best()]), 0.0
    x0 = float(fine.offsets[fine.best()])
    x = fine.offsets[ok] - x0
    a, b, _ = np.polyfit(x, fine.rms_m[ok] ** 2, 2)
    if a <= 0:
        return x0, 0.0
    vertex = float(np.clip(-b / (2 * a), x.min(), x.max()))
    return x0 + vertex, float(2 * a)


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
