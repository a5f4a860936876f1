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

import functools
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


def row_signal(roi: np.ndarray, mask: np.ndarray,
               min_pixels: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Mean gray level of each ROI row inside the LED region, 2 pixels away from its edges.

    The region is eroded by 2 pixels in every direction first, so that no row
    mixes in the blurred edge (left/right, the LED's top and bottom caps, or an
    occluder's edge).

    Parameters
    ----------
    roi : ndarray of shape (H, W), float32
    mask : ndarray of shape (H, W), bool
        Stripe-free LED region.
    min_pixels : int
        Rows with fewer interior pixels are left out.

    Returns
    -------
    rows : ndarray of shape (R,), int
        ROI row indices used.
    signal : ndarray of shape (R,)
        Their mean levels.
    """
    inner = cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    count = inner.sum(axis=1)
    total = np.where(inner, roi, 0.0).sum(axis=1)
    rows = np.flatnonzero(count >= min_pixels)
    return rows, total[rows] / count[rows]


@functools.lru_cache(maxsize=512)
def _period_table(code: str, rows_per_bit: float, blur_rows: float,
                  step_rows: float) -> tuple[np.ndarray, float]:
    """One code period of the expected row signal, sampled every ~``step_rows`` rows.

    Each row integrates the code over one row time (the exposure), convolved
    with a Gaussian of ``blur_rows`` rows (the optics). Returns the periodic
    table and its exact sample step (the period divided into whole samples).
    """
    bits = np.frombuffer(code.encode("ascii"), dtype=np.uint8).astype(float) - 48.0
    period = len(bits) * rows_per_bit
    m = max(8, int(np.ceil(period / step_rows)))
    step = period / m
    sigma = float(np.sqrt(1.0 / 12.0 + blur_rows ** 2))
    sub = np.linspace(-3.0 * sigma, 3.0 * sigma, 25)
    weight = np.exp(-0.5 * (sub / sigma) ** 2)
    weight /= weight.sum()
    pos = np.arange(m)[:, None] * step + sub[None, :]
    idx = np.floor(pos / rows_per_bit).astype(np.int64) % len(bits)
    return (bits[idx] @ weight).astype(np.float32), step


def _interp_index(rows_rel: np.ndarray, step: float, m: int) -> tuple[np.ndarray, np.ndarray,
                                                                       np.ndarray]:
    """Indices (P, R) and weights into an m-sample periodic table, for every phase and row."""
    pos = (rows_rel[None, :] / step + np.arange(m)[:, None]) % m
    i0 = np.floor(pos).astype(np.int64)
    return i0, (i0 + 1) % m, (pos - i0).astype(np.float32)


def code_templates(led: Led, rows_rel: np.ndarray, row_time_s: float, phase_step_rows: float,
                   blur_rows: tuple[float, ...] | float = 0.0) -> np.ndarray:
    """Expected signals (B, P, R) of ``led`` at rows ``rows_rel``: B blurs x P cyclic phases.

    Phases are spaced about ``phase_step_rows`` over one code period; values are
    interpolated from the cached periodic tables (:func:`_period_table`). A
    single ``blur_rows`` value gives shape (P, R).
    """
    blurs = (blur_rows,) if isinstance(blur_rows, float | int) else tuple(blur_rows)
    p = led.rows_per_bit(row_time_s)
    tables = np.stack([_period_table(led.code, p, float(b), float(phase_step_rows))[0]
                       for b in blurs])
    step = _period_table(led.code, p, float(blurs[0]), float(phase_step_rows))[1]
    i0, i1, frac = _interp_index(rows_rel, step, tables.shape[1])
    out = tables[:, i0] * (1.0 - frac) + tables[:, i1] * frac
    return out if not isinstance(blur_rows, float | int) else out[0]


def _best_scores(leds: list[Led], rows_rel: np.ndarray, signal: np.ndarray, row_time_s: float,
                 params: DecodeParams) -> np.ndarray:
    """Best correlation (L,) of each LED over blurs and phases; LEDs sharing a code length and
    bit rate share one index computation."""
    scores = np.full(len(leds), -1.0)
    groups: dict[tuple[int, float], list[int]] = {}
    for k, led in enumerate(leds):
        groups.setdefault((len(led.code), led.rows_per_bit(row_time_s)), []).append(k)
    for (_, p), members in groups.items():
        tabs = [[_period_table(leds[k].code, p, float(b), float(params.phase_step_rows))
                 for b in params.blur_rows] for k in members]
        step = tabs[0][0][1]
        table = np.stack([[t for t, _ in row] for row in tabs])        # (G, B, m)
        i0, i1, frac = _interp_index(rows_rel, step, table.shape[2])
        templ = table[:, :, i0] * (1.0 - frac) + table[:, :, i1] * frac  # (G, B, P, R)
        best = _ncc(templ, signal).reshape(len(members), -1).max(axis=1)
        scores[members] = best
    return scores


def _ncc(templates: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """Normalised correlation of each template row (..., R) with ``signal`` (R,)."""
    s = (signal - signal.mean()).astype(np.float32)
    t = templates - templates.mean(axis=-1, keepdims=True)
    denom = np.linalg.norm(t, axis=-1) * max(float(np.linalg.norm(s)), 1e-12)
    return np.where(denom > 0, t @ s / np.maximum(denom, 1e-12), -1.0)


def decode(rows: np.ndarray, signal: np.ndarray, leds: list[Led], row_time_s: float,
           params: DecodeParams = DecodeParams(), span_rows: float | None = None) -> Decoded:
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
    span_rows : float, optional
        Rows the LED region spans in the frame (default: the span of ``rows``);
        the code periods shown are counted on it.

    Returns
    -------
    Decoded
    """
    if len(rows) < 4:
        return Decoded(None, 0.0, 0.0, 0.0, 0.0, "too few rows")
    rel = (rows - rows[0]).astype(float)
    span = float(rel[-1] + 1) if span_rows is None else float(span_rows)
    scores = _best_scores(leds, rel, signal, row_time_s, params)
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
