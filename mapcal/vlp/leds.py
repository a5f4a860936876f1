"""LED database ``leds.yaml``: ids, world positions, diameters and OOK codes (DESIGN.md 4.10).

Each LED broadcasts its bit ``code`` cyclically at ``bit_rate_hz``. Two LEDs
whose light signals are the same up to a time shift (equal codes under cyclic
shift, or codes that repeat a shorter pattern at a proportional bit rate)
cannot be told apart by any camera and are refused.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.errors import InputError
from mapcal.imageio import load_yaml_mapping
from mapcal.layout import normalise_id
from mapcal.vlp.camera import yaml_number
from mapcal.yamlio import dump_yaml

#: Longest code accepted, bits.
MAX_CODE_BITS = 64


@dataclass(frozen=True)
class Led:
    """One ceiling LED.

    Attributes
    ----------
    id : str
        The id as the layout and the VLP stream name it.
    world : ndarray of shape (3,)
        Centre of the LED disk, world frame, metres (z = height above the floor).
    diameter_m : float
        Diameter of the lit disk, metres.
    code : str
        OOK bits, e.g. ``"10110010"``; 1 = on.
    bit_rate_hz : float
        Bits per second.
    """

    id: str
    world: np.ndarray
    diameter_m: float
    code: str
    bit_rate_hz: float

    @property
    def bits(self) -> np.ndarray:
        """The code as an int8 array of 0/1."""
        return np.frombuffer(self.code.encode("ascii"), dtype=np.uint8).astype(np.int8) - 48

    def rows_per_bit(self, row_time_s: float) -> float:
        """Image rows per bit, ``1 / (bit_rate_hz * row_time_s)``."""
        return 1.0 / (self.bit_rate_hz * row_time_s)


def primitive_root(code: str) -> str:
    """The shortest pattern whose repetition is ``code`` (``"1010"`` -> ``"10"``)."""
    n = len(code)
    for k in range(1, n + 1):
        if n % k == 0 and code[:k] * (n // k) == code:
            return code[:k]
    return code  # pragma: no cover - k = n always matches


def canonical_rotation(code: str) -> str:
    """The lexicographically smallest cyclic shift of ``code``."""
    return min(code[i:] + code[:i] for i in range(len(code)))


def same_signal(a: Led, b: Led) -> bool:
    """True when LEDs ``a`` and ``b`` emit the same light signal up to a time shift.

    Codes are compared under cyclic shift after reducing each to its primitive
    pattern; at different bit rates whose ratio is a whole number the slower
    code is first expanded to the faster rate (``"10"`` at 1 kHz is
    ``"1100"`` at 2 kHz).
    """
    fast, slow = (a, b) if a.bit_rate_hz >= b.bit_rate_hz else (b, a)
    ratio = fast.bit_rate_hz / slow.bit_rate_hz
    k = round(ratio)
    if abs(ratio - k) > 1e-9 * ratio:
        return False
    slow_code = "".join(c * k for c in slow.code)
    ra, rb = primitive_root(fast.code), primitive_root(slow_code)
    return len(ra) == len(rb) and canonical_rotation(ra) == canonical_rotation(rb)


def _led(entry: Any, i: int, where: str) -> Led:
    at = f"{where}: leds[{i}]"
    if not isinstance(entry, dict):
        raise InputError(f"{at}: must be a mapping {{id, world, diameter_m, code, bit_rate_hz}}")
    for key in ("id", "world", "diameter_m", "code", "bit_rate_hz"):
        if key not in entry:
            raise InputError(f"{at}: missing key '{key}' (each LED needs id, world [x, y, z], "
                             "diameter_m, code and bit_rate_hz; docs/formats.md)")
    led_id = normalise_id(entry["id"], f"{at}.id")
    world = entry["world"]
    if not isinstance(world, list) or len(world) != 3:
        raise InputError(f"{at} (id {led_id}): 'world' must be [x, y, z] in metres (z = the "
                         f"LED's height above the floor), got {world!r}")
    xyz = np.array([yaml_number(v, f"{at}.world[{j}]") for j, v in enumerate(world)])
    diameter = yaml_number(entry["diameter_m"], f"{at}.diameter_m")
    if not 0.005 <= diameter <= 5.0:
        raise InputError(f"{at} (id {led_id}): diameter_m must be the lit disk's diameter in "
                         f"metres, 0.005..5, got {entry['diameter_m']!r}")
    code = entry["code"]
    if isinstance(code, int) and not isinstance(code, bool):
        code = str(code)  # an unquoted 10110010 reads as an int; its digits are the bits
    if not isinstance(code, str) or not code or set(code) - {"0", "1"}:
        raise InputError(f"{at} (id {led_id}): 'code' must be a string of 0 and 1, e.g. "
                         f"\"10110010\", got {entry['code']!r}")
    if len(code) > MAX_CODE_BITS or "0" not in code or "1" not in code:
        raise InputError(f"{at} (id {led_id}): 'code' must have 2..{MAX_CODE_BITS} bits with "
                         f"both 0 and 1 (a constant light shows no stripes), got {code!r}")
    rate = yaml_number(entry["bit_rate_hz"], f"{at}.bit_rate_hz")
    if not 0 < rate <= 1e7:
        raise InputError(f"{at} (id {led_id}): bit_rate_hz must be > 0, got "
                         f"{entry['bit_rate_hz']!r}")
    return Led(led_id, xyz, diameter, code, rate)


def read_leds(path: str | os.PathLike[str]) -> list[Led]:
    """Read ``leds.yaml`` and check that every LED can be identified.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    list of Led
        In file order.

    Raises
    ------
    InputError
        Missing keys (e.g. ``diameter_m``), bad values, duplicate ids, or two LEDs
        whose signals are equal up to a shift (:func:`same_signal`).
    """
    p = Path(path)
    data = load_yaml_mapping(p, what="LED database")
    entries = data.get("leds")
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{p}: expected a list 'leds: [{{id, world, diameter_m, code, "
                         "bit_rate_hz}, ...]' with at least one LED")
    leds = [_led(e, i, str(p)) for i, e in enumerate(entries)]
    seen: dict[str, int] = {}
    for i, led in enumerate(leds):
        if led.id.lower() in seen:
            raise InputError(f"{p}: leds[{i}] repeats id {led.id!r} of "
                             f"leds[{seen[led.id.lower()]}]")
        seen[led.id.lower()] = i
    for i, a in enumerate(leds):
        for b in leds[i + 1:]:
            if same_signal(a, b):
                raise InputError(
                    f"{p}: LEDs {a.id} (code {a.code} at {a.bit_rate_hz:g} Hz) and {b.id} "
                    f"(code {b.code} at {b.bit_rate_hz:g} Hz) send the same signal up to a "
                    "cyclic shift, so no camera can tell them apart; give one a different code")
    return leds


def leds_yaml(leds: list[Led]) -> str:
    """``leds.yaml`` text for ``leds``."""
    entries = [{"id": int(led.id) if led.id.isdigit() else led.id,
                "world": [round(float(v), 4) for v in led.world],
                "diameter_m": round(led.diameter_m, 4), "code": led.code,
                "bit_rate_hz": float(led.bit_rate_hz)} for led in leds]
    return dump_yaml({"leds": entries}, sort_keys=False, default_flow_style=None)


def longest_off_run_s(leds: list[Led]) -> float:
    """Longest time any LED stays off (cyclic run of 0 bits), seconds."""
    worst = 0.0
    for led in leds:
        doubled = led.code * 2
        run = max(len(r) for r in doubled.split("1"))
        worst = max(worst, min(run, len(led.code)) / led.bit_rate_hz)
    return worst if math.isfinite(worst) else 0.0


def cyclic_distance(a: str, b: str) -> int:
    """Smallest Hamming distance between equal-length codes ``a`` and any cyclic shift of ``b``."""
    if len(a) != len(b):
        raise ValueError("codes of different lengths")
    return min(sum(x != y for x, y in zip(a, b[i:] + b[:i], strict=True)) for i in range(len(b)))


def distinct_codes(count: int, bits: int = 8) -> list[str]:
    """``count`` codes of ``bits`` bits, far apart under cyclic shift (greedy choice).

    Candidates are the aperiodic necklaces (one per rotation class) with both
    symbols and a balanced number of ones (within one of half), so the LED's mean
    brightness is the same for all. Codes are taken greedily, each maximising
    its smallest cyclic Hamming distance to those taken, ties by value.

    Raises
    ------
    ValueError
        When fewer than ``count`` such codes exist.
    """
    classes = sorted({canonical_rotation(format(v, f"0{bits}b")) for v in range(1, 2 ** bits - 1)})
    cands = [c for c in classes if primitive_root(c) == c and abs(c.count("1") - bits / 2) <= 1]
    if len(cands) < count:
        raise ValueError(f"only {len(cands)} distinct balanced {bits}-bit codes exist")
    chosen = [cands[-1]]
    while len(chosen) < count:
        best = max((c for c in cands if c not in chosen),
                   key=lambda c: (min(cyclic_distance(c, x) for x in chosen), c))
        chosen.append(best)
    return chosen
