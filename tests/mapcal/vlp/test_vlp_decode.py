"""OOK decoding against known codes, under every cyclic shift (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.vlp.decode import DecodeParams, code_templates, decode
from mapcal.vlp.leds import Led, cyclic_distance, distinct_codes, same_signal

ROW_TIME = 2e-5
CODES = distinct_codes(8)
LEDS = [Led(str(i + 1), np.zeros(3), 0.175, c, 10_000.0) for i, c in enumerate(CODES)]  # 5 rows/bit


def _signal(led: Led, shift_rows: float, n_rows: int, rng: np.random.Generator) -> np.ndarray:
    """Row levels of ``led`` shifted by ``shift_rows`` (off 90, on 230), with noise."""
    rows = np.arange(n_rows, dtype=float)
    t = code_templates(led, rows + shift_rows, ROW_TIME, 1.0)[0]
    return 90.0 + 140.0 * t + rng.normal(0.0, 3.0, n_rows)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(which=st.integers(0, len(LEDS) - 1), shift=st.floats(0.0, 40.0),
       extra=st.integers(0, 40), first_row=st.integers(0, 1000))
def test_decodes_every_code_under_any_cyclic_shift(which: int, shift: float, extra: int,
                                                   first_row: int) -> None:
    led = LEDS[which]
    n = 60 + extra  # >= 1.5 periods of 40 rows
    sig = _signal(led, shift, n, np.random.default_rng(which * 1000 + extra))
    got = decode(np.arange(first_row, first_row + n), sig, LEDS, ROW_TIME)
    assert got.index == which, got


@settings(max_examples=30, deadline=None, derandomize=True)
@given(which=st.integers(0, len(LEDS) - 1), shift=st.floats(0.0, 40.0), n=st.integers(4, 59))
def test_unknown_when_rows_span_less_than_one_and_a_half_periods(which: int, shift: float,
                                                                 n: int) -> None:
    sig = _signal(LEDS[which], shift, n, np.random.default_rng(n))
    got = decode(np.arange(n), sig, LEDS, ROW_TIME)
    assert got.index is None and got.reason == "too few rows"


def test_gaps_in_rows_behind_an_occluder_still_decode() -> None:
    led = LEDS[3]
    sig = _signal(led, 7.0, 90, np.random.default_rng(3))
    keep = np.r_[0:30, 55:90]          # rows 30..54 hidden
    got = decode(np.arange(90)[keep], sig[keep], LEDS, ROW_TIME)
    assert got.index == 3


def test_noise_only_is_not_an_id() -> None:
    sig = 150.0 + np.random.default_rng(0).normal(0.0, 20.0, 100)
    assert decode(np.arange(100), sig, LEDS, ROW_TIME).index is None


def test_ambiguous_codes_answer_unknown() -> None:
    near = [Led("a", np.zeros(3), 0.175, "00010111", 1e4), Led("b", np.zeros(3), 0.175, "00011111", 1e4)]
    assert cyclic_distance(near[0].code, near[1].code) == 1
    sig = _signal(near[0], 0.0, 60, np.random.default_rng(1))
    strict = decode(np.arange(60), sig, near, ROW_TIME, DecodeParams(min_margin=0.3))
    assert strict.index is None and strict.reason == "ambiguous"


@settings(max_examples=40, deadline=None, derandomize=True)
@given(code=st.text("01", min_size=2, max_size=16).filter(lambda c: "0" in c and "1" in c),
       k=st.integers(0, 15))
def test_same_signal_under_cyclic_shift(code: str, k: int) -> None:
    k %= len(code)
    a = Led("a", np.zeros(3), 0.1, code, 1000.0)
    b = Led("b", np.zeros(3), 0.1, code[k:] + code[:k], 1000.0)
    assert same_signal(a, b)
    slow = Led("c", np.zeros(3), 0.1, code, 500.0)
    doubled = Led("d", np.zeros(3), 0.1, "".join(c * 2 for c in code), 1000.0)
    assert same_signal(slow, doubled)


def test_distinct_codes_are_distinct() -> None:
    for i, a in enumerate(LEDS):
        for b in LEDS[i + 1:]:
            assert not same_signal(a, b)
            assert cyclic_distance(a.code, b.code) >= 2
