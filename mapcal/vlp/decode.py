"""LED identity from the rolling-shutter stripes (on-off keying, DESIGN.md 4.10).

Row ``r`` of a frame is exposed at ``t0 + r * row_time_s``, so an LED sending
its bit code cyclically at ``bit_rate_hz`` lights its rows in stripes
``p = 1 / (bit_rate_hz * row_time_s)`` rows per bit. :func:`row_signal` averages
each row of the LED region; :func:`decode` correlates that signal with every
LED's code at every cyclic shift (sub-row phase steps) and answers the LED with
the best normalised correlation -- or ``None`` ("unknown") when the region
spans fewer than ``min_periods`` code periods of rows, the best correlation is
weak, or a second LED matches almost as well. A wrong id is worse than none.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mapcal.vlp.leds import Led


@dataclass(frozen=True)
class DecodeParams:
    """Decision rules of :func:`decode`.

    Attributes
    ----------
    min_periods : float
        Rows spanned must cover this many code periods (1.5: fewer cannot identify
        an 8-bit code under cyclic shift).
    min_score : float
        Smallest normalised correlation accepted (0..1).
    min_margin : float
        Best correlation minus the best of any other LED, at least.
    min_residual_ratio : float
        The runner-up LED must leave at least this many times the unexplained
        signal variance (``1 - ncc^2``) of the best: near-perfect matches are
        decisive even when the correlations differ little.
    phase_step_rows : float
        Cyclic-shift search step, rows.
    blur_rows : tuple of float
        Optical blur hypotheses (Gaussian sigma, rows); the best is used.
    """

    min_periods: float = 1.5
    min_score: float = 0.8
    min_margin: float = 0.03
    min_residual_ratio: float = 3.0
    phase_step_rows: float = 0.25
    blur_rows: tuple[float, ...] = (0.3, 0.8, 1.3)


@dataclass(frozen=True)
class Decoded:
    """Outcome of :func:`decode`.

    Attributes
    ----------
    index : int or None
        Index into the LED list, None = unknown.
    score : float
        Best correlation (of the best LED).
    margin : float
        Best minus the runner-up LED's correlation (1.0 with a single LED).
    residual_ratio : float
        Runner-up's unexplained variance over the best's (inf with a single LED).
    periods : float
        Code periods of the best LED spanned by the rows.
    reason : str
        Why it is unknown ("" when decoded).
    """

    index: int | None
    score: float
    margin: float
    residual_ratio: float
    periods: float
    reason: str


def row_signal(roi: np.ndarray, mask: np.ndarray, min_fraction: float = 0.3,
               min_pixels: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Mean gray level of each ROI row inside the LED region, away from its left/right edges.

    Parameters
    ----------
    roi : ndarray of shape (H, W), float32
    mask : ndarray of shape (H, W), bool
        Stripe-free LED region.
    min_fraction : float
        Rows whose interior is shorter than this fraction of the longest row are
        left out (the caps, where blur drags the level down).
    min_pixels : int
        Rows with fewer interior pixels are left out.

    Returns
    -------
    rows : ndarray of shape (R,), int
        ROI row indices used.
    signal : ndarray of shape (R,)
        Their mean levels.
    """
    inner = cv2.erode(mask.astype(np.uint8), np.ones((1, 5), np.uint8)).astype(bool)
    count = inner.sum(axis=1)
    total = np.where(inner, roi, 0.0).sum(axis=1)
    rows = np.flatnonzero((count >= min_pixels) & (count >= min_fraction * count.max()))
    return rows, total[rows] / count[rows]


def code_templates(led: Led, rows_rel: np.ndarray, row_time_s: float, phase_step_rows: float,
                   blur_rows: float = 0.0) -> np.ndarray:
    """Expected signals (P, R) of ``led`` at the rows ``rows_rel`` for P cyclic phases.

    Each row integrates the code over one row time (the exposure) convolved with
    a Gaussian of ``blur_rows`` rows (the optics), by weighted sub-samples.
    """
    p = led.rows_per_bit(row_time_s)
    bits = led.bits.astype(float)
    n = len(bits)
    phases = np.arange(0.0, n * p, phase_step_rows)
    sigma = float(np.sqrt(1.0 / 12.0 + blur_rows ** 2))
    sub = np.linspace(-3.0 * sigma, 3.0 * sigma, 15)
    weight = np.exp(-0.5 * (sub / sigma) ** 2)
    weight /= weight.sum()
    pos = rows_rel[None, :, None] + phases[:, None, None] + sub[None, None, :]
    idx = np.floor(pos / p).astype(np.int64) % n
    return bits[idx] @ weight


def _ncc(templates: np.ndarray, signal: np.ndarray) -> np.ndarray:
    s = signal - signal.mean()
    t = templates - templates.mean(axis=1, keepdims=True)
    denom = np.linalg.norm(t, axis=1) * max(float(np.linalg.norm(s)), 1e-12)
    return np.where(denom > 0, t @ s / np.maximum(denom, 1e-12), -1.0)


def decode(rows: np.ndarray, signal: np.ndarray, leds: list[Led], row_time_s: float,
           params: DecodeParams = DecodeParams()) -> Decoded:
    """Identify the LED whose code under some cyclic shift explains the row signal.

    Parameters
    ----------
    rows : ndarray of shape (R,), int
        Frame rows of the samples (gaps allowed, e.g. behind an occluder).
    signal : ndarray of shape (R,)
        Mean LED level per row.
    leds : list of Led
    row_time_s : float
    params : DecodeParams

    Returns
    -------
    Decoded
    """
    if len(rows) < 4:
        return Decoded(None, 0.0, 0.0, 0.0, 0.0, "too few rows")
    rel = (rows - rows[0]).astype(float)
    span = float(rel[-1] + 1)
    scores = np.array([max(_ncc(code_templates(led, rel, row_time_s, params.phase_step_rows, b),
                                signal).max() for b in params.blur_rows) for led in leds])
    order = np.argsort(scores)[::-1]
    best = int(order[0])
    score = float(scores[best])
    second = float(scores[order[1]]) if len(leds) > 1 else -1.0
    margin = score - second if len(leds) > 1 else 1.0
    ratio = (1.0 - second ** 2) / max(1.0 - score ** 2, 1e-12) if second > 0 else np.inf
    led = leds[best]
    periods = span / (len(led.code) * led.rows_per_bit(row_time_s))
    out = (score, margin, float(ratio), periods)
    if periods < params.min_periods:
        return Decoded(None, *out, "too few rows")
    if score < params.min_score:
        return Decoded(None, *out, "weak match")
    if margin < params.min_margin or ratio < params.min_residual_ratio:
        return Decoded(None, *out, "ambiguous")
    return Decoded(best, *out, "")
