"""Robot attitude from the IMU, ``tilt.csv`` with ``t,roll,pitch,yaw`` (radians, DESIGN.md 4.10).

Roll, pitch and yaw are ROS's fixed-axis angles of base_link in the world frame
(``R = Rz(yaw) Ry(pitch) Rx(roll)``); yaw is the azimuth in the world frame.
Samples are interpolated linearly (yaw unwrapped) at each frame time.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapcal.errors import InputError
from mapcal.imageio import read_text_file

#: Largest tilt.csv read, bytes.
MAX_TILT_BYTES = 512 << 20
COLUMNS = ("t", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Tilt:
    """Attitude samples.

    Attributes
    ----------
    t : ndarray of shape (N,)
        Increasing times, seconds (the frames' clock).
    rpy : ndarray of shape (N, 3)
        Roll, pitch, yaw, radians (yaw unwrapped).
    path : str
        Where it came from, for messages.
    """

    t: np.ndarray
    rpy: np.ndarray
    path: str = "tilt"

    def at(self, times: np.ndarray, max_gap_s: float = 0.1) -> np.ndarray:
        """Roll, pitch, yaw at ``times`` (linear; yaw along the unwrapped track).

        Parameters
        ----------
        times : ndarray of shape (M,)
            Seconds.
        max_gap_s : float
            A sample must lie within this many seconds before and after each time.

        Returns
        -------
        ndarray of shape (M, 3)
            Radians; yaw wrapped to (-pi, pi].

        Raises
        ------
        InputError
            When a time lies outside the samples or in a gap wider than allowed.
        """
        times = np.asarray(times, dtype=float)
        if len(times) == 0:
            return np.zeros((0, 3))
        j = np.searchsorted(self.t, times, side="right")
        inside = (j >= 1) & (j <= len(self.t))
        exact = np.isin(times, self.t)
        lo = np.clip(j - 1, 0, len(self.t) - 1)
        hi = np.clip(j, 0, len(self.t) - 1)
        ok = exact | (inside & (j < len(self.t)) & (times - self.t[lo] <= max_gap_s)
                      & (self.t[hi] - times <= max_gap_s))
        if not ok.all():
            bad = float(times[~ok][0])
            raise InputError(
                f"{self.path}: tilt does not cover frame time {bad:.6f} s (samples span "
                f"{self.t[0]:.6f}..{self.t[-1]:.6f} s; each frame needs a sample within "
                f"{max_gap_s:g} s before and after it); record the IMU over the whole run")
        out = np.column_stack([np.interp(times, self.t, self.rpy[:, k]) for k in range(3)])
        out[:, 2] = np.arctan2(np.sin(out[:, 2]), np.cos(out[:, 2]))
        return out


def read_tilt(path: str | os.PathLike[str]) -> Tilt:
    """Read ``tilt.csv`` (header ``t,roll,pitch,yaw``; ``#`` comment lines allowed).

    Raises
    ------
    InputError
        Missing file or columns, non-numeric or non-finite values (named by line),
        times not increasing, |roll| or |pitch| >= 90 degrees.
    """
    p = Path(path)
    text = read_text_file(p, what="tilt CSV", max_bytes=MAX_TILT_BYTES)
    rows = [(n + 1, line) for n, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if len(rows) < 2:
        raise InputError(f"{p}: tilt CSV needs a header 't,roll,pitch,yaw' and at least one row")
    parsed = list(csv.reader(io.StringIO("\n".join(line for _, line in rows))))
    header = [h.strip().lower() for h in parsed[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise InputError(f"{p}: tilt CSV header {','.join(header)!r} lacks column(s) "
                         f"{', '.join(missing)}; expected 't,roll,pitch,yaw' (radians)")
    idx = [header.index(c) for c in COLUMNS]
    values = np.empty((len(parsed) - 1, 4))
    for r, ((line_no, _), row) in enumerate(zip(rows[1:], parsed[1:], strict=True)):
        if len(row) != len(header):
            raise InputError(f"{p}: tilt CSV line {line_no} has {len(row)} fields, the header "
                             f"has {len(header)}")
        for c, k in enumerate(idx):
            try:
                v = float(row[k])
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"{p}: tilt CSV line {line_no}, column '{COLUMNS[c]}': expected "
                                 f"a finite number, got {row[k].strip()!r}")
            values[r, c] = v
    t = values[:, 0]
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise InputError(f"{p}: tilt CSV times must increase; line {rows[k + 2][0]} has t = "
                         f"{t[k + 1]!r} after {t[k]!r}")
    if np.any(np.abs(values[:, 1:3]) >= math.pi / 2):
        raise InputError(f"{p}: tilt CSV roll and pitch must be radians within +-pi/2 (a "
                         "ceiling camera cannot see the ceiling upside down); were degrees given?")
    rpy = values[:, 1:].copy()
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    return Tilt(t, rpy, str(p))


def tilt_csv(t: np.ndarray, rpy: np.ndarray) -> bytes:
    """``t,roll,pitch,yaw`` CSV text for samples ``t`` (N,) and ``rpy`` (N, 3), radians."""
    lines = ["t,roll,pitch,yaw"]
    lines += [f"{a:.6f},{r:.7f},{q:.7f},{y:.7f}"
              for a, (r, q, y) in zip(t, np.arctan2(np.sin(rpy), np.cos(rpy)), strict=True)]
    return ("\n".join(lines) + "\n").encode("ascii")
