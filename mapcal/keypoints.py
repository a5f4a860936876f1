"""Key points from time-stamped positions: VLP and SLAM readers, association by time, grouping.

- VLP observations (docs/formats.md): CSV with header ``t,landmark_id,x,y``
  (optional ``z``, ``yaw``): the robot's position in the world frame (m) while
  it sees a landmark.
- SLAM poses (§4.4): TUM trajectory (``t tx ty tz qx qy qz qw``, ``#``
  comments) or CSV ``t,x,y,yaw``: the robot in the SLAM map frame.
- :func:`associate` (§4.5) pairs each VLP observation with the SLAM pose
  interpolated at its time; :func:`group_keypoints` reduces the pairs to one
  key point per landmark (median centre, count, spread).

Readers sort out-of-order samples and drop repeated timestamps, and say how
many in the returned object; nothing is dropped silently.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapcal.errors import AssociationError, InputError, SizeLimitError, short_repr
from mapcal.ids import id_text
from mapcal.imageio import path_exists

#: Largest observation / trajectory file read, in bytes (256 MiB).
MAX_STREAM_BYTES = 256 << 20


@dataclass(frozen=True, eq=False)
class VlpObservations:
    """VLP observations, sorted by time.

    Attributes
    ----------
    t : ndarray of shape (N,)
        Seconds on the VLP clock.
    landmark_id : ndarray of shape (N,), str
        The landmark seen (normalised id).
    xy : ndarray of shape (N, 2)
        Robot position in the world frame, metres.
    path : Path or None
    n_reordered : int
        Rows that were out of time order in the file (now sorted).
    n_duplicates : int
        Rows dropped because the same landmark was reported twice at one time.
    """

    t: np.ndarray
    landmark_id: np.ndarray
    xy: np.ndarray
    path: Path | None = None
    n_reordered: int = 0
    n_duplicates: int = 0

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass(frozen=True, eq=False)
class SlamTrajectory:
    """SLAM poses with strictly increasing timestamps.

    Attributes
    ----------
    t : ndarray of shape (M,)
        Seconds on the SLAM clock, strictly increasing.
    pose : ndarray of shape (M, 3)
        (x, y, yaw) of the robot in the SLAM frame: metres, radians.
    path : Path or None
    n_reordered : int
        Samples that were out of time order in the file.
    n_duplicates : int
        Samples dropped because their timestamp repeated an earlier one (the
        first pose of each timestamp is kept).
    """

    t: np.ndarray
    pose: np.ndarray
    path: Path | None = None
    n_reordered: int = 0
    n_duplicates: int = 0

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass(frozen=True, eq=False)
class Association:
    """VLP observations paired with interpolated SLAM poses.

    Attributes
    ----------
    pose : ndarray of shape (N, 3)
        SLAM (x, y, yaw) at each observation's time; rows of unpaired
        observations are copies of the nearest pose and must not be used.
    paired : ndarray of shape (N,), bool
        True where SLAM samples lie within ``max_dt`` on both sides.
    """

    pose: np.ndarray
    paired: np.ndarray

    @property
    def n_paired(self) -> int:
        """Number of paired observations."""
        return int(np.count_nonzero(self.paired))

    @property
    def n_unpaired(self) -> int:
        """Number of observations without a SLAM pose."""
        return int(self.paired.size - self.n_paired)


@dataclass(frozen=True)
class KeyPoint:
    """One landmark's key point: where the robot was, by VLP (world) and by SLAM.

    Attributes
    ----------
    landmark : str
        Landmark id.
    n : int
        Paired observations used.
    vlp_xy : tuple of 2 floats
        Median VLP position, world frame, metres.
    slam_xy : tuple of 2 floats
        Median SLAM position, SLAM frame, metres.
    spread_m : float
        Median distance of the SLAM positions from their centre, metres
        (how still the robot stood; VLP noise adds to the VLP spread).
    vlp_spread_m : float
        The same for the VLP positions.
    """

    landmark: str
    n: int
    vlp_xy: tuple[float, float]
    slam_xy: tuple[float, float]
    spread_m: float
    vlp_spread_m: float


# --------------------------------------------------------------------------- reading


#: Largest |x| or |y| of a position in a stream, metres (far beyond any building; larger values
#: are a unit or format mistake and would overflow the fits).
MAX_POSITION_M = 1e7


def _check_positions(xy: np.ndarray, path: Path, what: str) -> None:
    """Refuse positions beyond :data:`MAX_POSITION_M`, naming the first (by row)."""
    far = np.abs(xy) > MAX_POSITION_M
    if far.any():
        row = int(np.argmax(far.any(axis=1)))
        raise InputError(f"{path}: {what} row {row + 1}: position ({short_repr(float(xy[row, 0]))}, "
                         f"{short_repr(float(xy[row, 1]))}) is more than {MAX_POSITION_M:g} m from "
                         "the origin; check the units and columns")


def _stream_lines(path: Path, what: str) -> Iterator[str]:
    """The file's lines, read lazily (UTF-8, a BOM dropped), after the size check.

    The whole text is never held: readers turn the lines into arrays chunk by
    chunk. Raises :class:`InputError` for a missing file, non-UTF-8 text or NUL
    bytes and :class:`SizeLimitError` above :data:`MAX_STREAM_BYTES`.
    """
    if not path_exists(path, what):
        raise InputError(f"{path}: {what} not found; check the path")
    if not path.is_file():
        raise InputError(f"{path}: {what} is not a file")
    size = path.stat().st_size
    if size > MAX_STREAM_BYTES:
        raise SizeLimitError(f"{path}: {what} is {size} bytes, above the {MAX_STREAM_BYTES}-byte "
                             "limit; is this the right file?")
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            for line in fh:
                if "\x00" in line:
                    raise InputError(f"{path}: {what} contains NUL bytes; is this a text file?")
                yield line
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: {what} is not UTF-8 text ({exc.reason})") from exc
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from exc


def _numeric_column(values: Sequence[str], lines: Sequence[int], name: str, path: Path,
                    what: str) -> np.ndarray:
    """Column of floats; the first unparsable or non-finite cell is named by line."""
    try:
        col = np.array(values, dtype=float)
    except ValueError:
        col = None
    if col is None or not np.isfinite(col).all():
        for text, line in zip(values, lines, strict=True):
            try:
                ok = math.isfinite(float(text))
            except ValueError:
                ok = False
            if not ok:
                raise InputError(f"{path}: {what} line {line}, column '{name}': expected a finite "
                                 f"number, got {short_repr(text.strip())}")
    assert col is not None
    return col


#: Rows parsed per chunk: text is turned into arrays chunk by chunk, so memory stays a small
#: multiple of the file's size (never text + lines + rows + columns of the whole file at once).
CHUNK_ROWS = 1 << 16


def _csv_rows(path: Path, text: Iterable[str], what: str, required: Sequence[str],
              optional: Sequence[str], text_columns: Sequence[str] = ()
              ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Columns of a CSV file with a header, and each row's line number.

    Numeric columns come back as float arrays (checked finite, the first bad
    cell named by line), ``text_columns`` as str arrays. Rows are parsed in
    chunks of :data:`CHUNK_ROWS`. Blank lines and ``#`` comment lines are
    skipped; a quoted field that spans lines, a row with the wrong number of
    fields and a field above the csv module's limit (128 KiB) are errors.
    """
    reader = csv.reader(text)
    header: list[str] | None = None
    index: dict[str, int] = {}
    parts: dict[str, list[np.ndarray]] = {}
    line_parts: list[np.ndarray] = []
    chunk: list[list[str]] = []
    chunk_lines: list[int] = []
    last_line = 0

    def flush() -> None:
        lines = np.array(chunk_lines, dtype=np.int64)
        for name, k in index.items():
            cells = [row[k] for row in chunk]
            parts[name].append(np.array(cells, dtype=str) if name in text_columns
                               else _numeric_column(cells, chunk_lines, name, path, what))
        line_parts.append(lines)
        chunk.clear()
        chunk_lines.clear()

    try:
        for row in reader:
            line_no = reader.line_num
            spanned = line_no - last_line
            last_line = line_no
            if not row or (len(row) == 1 and not row[0].strip()) or row[0].lstrip().startswith("#"):
                continue
            if spanned > 1:
                raise InputError(f"{path}: {what} line {line_no - spanned + 1}: a quoted field "
                                 "continues over the next line; CSV rows are one line each")
            if header is None:
                header = [h.strip().lower() for h in row]
                missing = [c for c in required if c not in header]
                if missing:
                    raise InputError(
                        f"{path}: {what} header {short_repr(','.join(header))} lacks column(s) "
                        f"{', '.join(missing)}; expected '{','.join(required)}'"
                        + (f" (optional {', '.join(optional)})" if optional else ""))
                index = {name: header.index(name) for name in (*required, *optional) if name in header}
                parts = {name: [] for name in index}
                continue
            if len(row) != len(header):
                raise InputError(f"{path}: {what} line {line_no} has {len(row)} fields, the header "
                                 f"has {len(header)}")
            chunk.append(row)
            chunk_lines.append(line_no)
            if len(chunk) >= CHUNK_ROWS:
                flush()
    except csv.Error as exc:
        raise InputError(f"{path}: {what} line {reader.line_num}: not a CSV row ({exc}); fields "
                         "are at most 128 KiB, one row per line") from exc
    if header is None:
        raise InputError(f"{path}: {what} is empty; expected a header "
                         f"'{','.join(required)}' and one row per sample")
    if chunk:
        flush()
    if not line_parts:
        raise InputError(f"{path}: {what} has a header but no data rows")
    return ({name: np.concatenate(arrs) for name, arrs in parts.items()},
            np.concatenate(line_parts))


def read_vlp_csv(path: str | os.PathLike[str]) -> VlpObservations:
    """Read VLP observations (CSV ``t,landmark_id,x,y[,z][,yaw]``, docs/formats.md).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    VlpObservations
        Sorted by time (stable); a row repeating the time and landmark of an
        earlier row is dropped and counted.

    Raises
    ------
    InputError
        Missing file, empty file, missing columns, non-numeric / NaN / inf
        values (named by line and column), bad landmark ids.
    """
    p = Path(os.fspath(path))
    what = "VLP CSV"
    # z and yaw are not used by the calibration, but checked like the rest
    cols, lines = _csv_rows(p, _stream_lines(p, what), what, ("t", "landmark_id", "x", "y"), ("z", "yaw"),
                            text_columns=("landmark_id",))
    t = cols["t"]
    xy = np.stack([cols["x"], cols["y"]], axis=1)
    _check_positions(xy, p, what)
    raw = cols["landmark_id"]
    uniq, where, inverse = np.unique(raw, return_index=True, return_inverse=True)
    del raw, cols
    names = [id_text(v, f"{p}: {what} line {lines[int(k)]}, column 'landmark_id'")
             for v, k in zip(uniq.tolist(), where, strict=True)]       # once per distinct id
    name_of, codes_of_names = np.unique(np.array(names, dtype=str), return_inverse=True)
    codes = codes_of_names.reshape(-1)[inverse.reshape(-1)].astype(np.int32)  # normalised id codes
    del inverse, lines
    order = np.argsort(t, kind="stable")
    n_reordered = _count_out_of_order(t)
    t, xy, codes = t[order], xy[order], codes[order]
    del order
    # a row repeating an earlier row's (time, landmark) is dropped: sort by (time, id) keeping
    # the time order among equals (stable), then every repeat follows its first occurrence
    by_key = np.lexsort((codes, t))
    ts, cs = t[by_key], codes[by_key]
    repeat = np.zeros(len(t), dtype=bool)
    repeat[by_key[1:]] = (ts[1:] == ts[:-1]) & (cs[1:] == cs[:-1])
    del by_key, ts, cs
    keep = ~repeat
    return VlpObservations(t=_frozen(t[keep]), landmark_id=_frozen(name_of[codes[keep]]),
                           xy=_frozen(xy[keep]), path=p, n_reordered=n_reordered,
                           n_duplicates=int(repeat.sum()))


def yaw_from_quaternion(qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, qw: np.ndarray) -> np.ndarray:
    """Yaw (radians, about +z) of unit quaternions given scalar-last (TUM order)."""
    return np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def read_slam_poses(path: str | os.PathLike[str]) -> SlamTrajectory:
    """Read SLAM poses: TUM (``t tx ty tz qx qy qz qw``) or CSV (``t,x,y,yaw``), docs/formats.md.

    The format is the CSV one when the first non-comment line is a header
    containing ``t``; otherwise TUM (whitespace separated, exactly 8 numbers per
    line, ``#`` comments, as evo reads it).

    Returns
    -------
    SlamTrajectory
        Sorted, with repeated timestamps dropped (first kept) and counted.

    Raises
    ------
    InputError
        Missing/empty file, wrong column count, missing CSV columns,
        non-numeric / NaN / inf values, a zero-length quaternion.
    """
    p = Path(os.fspath(path))
    what = "SLAM poses"
    first = next((ln for ln in _stream_lines(p, what)
                  if ln.strip() and not ln.lstrip().startswith("#")), None)
    if first is None:
        raise InputError(f"{p}: SLAM poses file is empty; expected TUM lines "
                         "'t tx ty tz qx qy qz qw' or a CSV with header 't,x,y,yaw'")
    if "," in first:                      # TUM is space separated; CSV needs a header row
        what = "SLAM CSV"
        cols, _ = _csv_rows(p, _stream_lines(p, what), what, ("t", "x", "y", "yaw"), ())
        t = cols["t"]
        pose = np.stack([cols["x"], cols["y"], cols["yaw"]], axis=1)
    else:
        t, pose = _parse_tum(p, _stream_lines(p, what))
    _check_positions(pose[:, :2], p, what)
    order = np.argsort(t, kind="stable")
    n_reordered = _count_out_of_order(t)
    t, pose = t[order], pose[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return SlamTrajectory(t=_frozen(t[keep]), pose=_frozen(pose[keep]), path=p,
                          n_reordered=n_reordered, n_duplicates=int(len(t) - keep.sum()))


def _parse_tum(p: Path, text: Iterable[str]) -> tuple[np.ndarray, np.ndarray]:
    names = ("t", "tx", "ty", "tz", "qx", "qy", "qz", "qw")
    blocks: list[np.ndarray] = []
    block_lines: list[np.ndarray] = []
    rows: list[list[str]] = []
    lines: list[int] = []

    def flush() -> None:
        cells = list(zip(*rows, strict=True))
        blocks.append(np.stack([_numeric_column(list(c), lines, name, p, "TUM")
                                for c, name in zip(cells, names, strict=True)], axis=1))
        block_lines.append(np.array(lines, dtype=np.int64))
        rows.clear()
        lines.clear()

    for n, line in enumerate(text):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = stripped.split()
        if len(fields) != 8:
            raise InputError(f"{p}: TUM line {n + 1} has {len(fields)} fields; TUM needs exactly 8 "
                             "('t tx ty tz qx qy qz qw', space separated)")
        rows.append(fields)
        lines.append(n + 1)
        if len(rows) >= CHUNK_ROWS:
            flush()
    if rows:
        flush()
    data = np.concatenate(blocks)
    t, tx, ty, _, qx, qy, qz, qw = data.T
    norm = np.sqrt(qx**2 + qy**2 + qz**2 + qw**2)
    bad = (norm < 1e-9) | ~np.isfinite(norm)
    if bad.any():
        bad_line = int(np.concatenate(block_lines)[int(np.argmax(bad))])
        raise InputError(f"{p}: TUM line {bad_line}: quaternion (qx, qy, qz, qw) has zero length "
                         "(or one too large to normalise)")
    yaw = yaw_from_quaternion(qx / norm, qy / norm, qz / norm, qw / norm)
    return t, np.stack([tx, ty, yaw], axis=1)


def _count_out_of_order(t: np.ndarray) -> int:
    """Samples earlier than some sample before them in the file."""
    return int(np.count_nonzero(t[1:] < np.maximum.accumulate(t)[:-1])) if t.size > 1 else 0


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a)
    out.setflags(write=False)
    return out


# --------------------------------------------------------------------------- association


def associate(vlp_t: np.ndarray, slam_t: np.ndarray, slam_pose: np.ndarray, max_dt: float = 0.1,
              time_offset: float = 0.0) -> Association:
    """Pair VLP observation times with SLAM poses interpolated at those times.

    ``time_offset`` is the VLP clock minus the SLAM clock, in seconds: the
    SLAM time of an observation is ``vlp_t − time_offset`` (so a VLP clock
    running 2 s ahead of the SLAM clock needs ``time_offset = 2``). An
    observation is paired when SLAM samples lie within ``max_dt`` seconds
    (inclusive) before and after that time, or one sample lies exactly on it;
    the pose is interpolated linearly in x, y and along the shorter arc in yaw.

    Parameters
    ----------
    vlp_t : ndarray of shape (N,)
        Observation times, VLP clock, seconds (any order).
    slam_t : ndarray of shape (M,)
        SLAM times, seconds, strictly increasing.
    slam_pose : ndarray of shape (M, 3)
        (x, y, yaw) per SLAM time: metres, radians.
    max_dt : float
        Largest gap to a SLAM sample on either side, seconds, ≥ 0.
    time_offset : float
        VLP clock minus SLAM clock, seconds.

    Returns
    -------
    Association

    Raises
    ------
    InputError
        ``max_dt`` negative or not finite, ``time_offset`` not finite, SLAM
        times not strictly increasing, or shapes that do not match.
    AssociationError
        No observation pairs with any SLAM pose (message gives both time ranges).

    Examples
    --------
    >>> a = associate(np.array([1.05]), np.array([1.0, 1.1]), np.array([[0, 0, 0], [1, 2, 0.2]]))
    >>> a.pose.round(6).tolist(), a.paired.tolist()
    ([[0.5, 1.0, 0.1]], [True])
    """
    tq = np.asarray(vlp_t, dtype=float) - float(time_offset)
    ts = np.asarray(slam_t, dtype=float)
    pose = np.asarray(slam_pose, dtype=float)
    if not (math.isfinite(max_dt) and max_dt >= 0):
        raise InputError(f"--max-dt must be a finite number of seconds >= 0, got {max_dt}")
    if not math.isfinite(time_offset):
        raise InputError(f"--time-offset must be a finite number of seconds, got {time_offset}")
    if ts.ndim != 1 or pose.shape != (ts.size, 3) or ts.size == 0:
        raise InputError(f"SLAM poses must be M times and M x 3 poses, got {ts.shape} and {pose.shape}")
    if ts.size > 1 and not (np.diff(ts) > 0).all():
        raise InputError("SLAM times must be strictly increasing (read them with read_slam_poses)")
    # tolerance for "the same instant": a few float64 ulps at the stamps' magnitude
    # (~2 us at Unix-epoch times), never a fraction of the stamps (that would be seconds)
    eps = max(1e-9, 8.0 * float(np.spacing(np.abs(ts).max())))
    hi = np.searchsorted(ts, tq, side="left")              # first SLAM time >= tq
    lo = hi - 1
    hi_c, lo_c = np.clip(hi, 0, ts.size - 1), np.clip(lo, 0, ts.size - 1)
    exact = (hi < ts.size) & (np.abs(ts[hi_c] - tq) <= eps)
    bracket = (lo >= 0) & (hi < ts.size) & (tq - ts[lo_c] <= max_dt + eps) & (ts[hi_c] - tq <= max_dt + eps)
    paired = exact | bracket
    span = np.where(hi_c > lo_c, ts[hi_c] - ts[lo_c], 1.0)
    w = np.where(exact, 1.0, np.clip((tq - ts[lo_c]) / span, 0.0, 1.0))[:, None]
    p0, p1 = pose[lo_c], pose[hi_c]
    xy = p0[:, :2] + w * (p1[:, :2] - p0[:, :2])
    dyaw = (p1[:, 2] - p0[:, 2] + math.pi) % (2 * math.pi) - math.pi
    yaw = (p0[:, 2] + w[:, 0] * dyaw + math.pi) % (2 * math.pi) - math.pi
    out = np.column_stack([xy, yaw])
    if tq.size and not paired.any():
        ranges = (f"VLP times {tq.min() + time_offset:.3f}...{tq.max() + time_offset:.3f} s, "
                  f"SLAM times {ts.min():.3f}...{ts.max():.3f} s")
        overlap = tq.max() >= ts.min() and tq.min() <= ts.max()
        gap = float(np.median(np.diff(ts))) if ts.size > 1 else float("inf")
        hint = (f"the streams overlap in time but SLAM samples are {gap:.3g} s apart (median): "
                "raise --max-dt" if overlap else
                "the usual cause is a clock offset: set --time-offset to the VLP clock minus the "
                f"SLAM clock (the starts differ by {tq.min() + time_offset - ts.min():.3f} s)")
        raise AssociationError(
            f"no VLP observation lies within --max-dt {max_dt:g} s of SLAM poses on both sides "
            f"(time offset {time_offset:g} s): {ranges}; {hint}")
    out.setflags(write=False)
    paired.setflags(write=False)
    return Association(pose=out, paired=paired)


# --------------------------------------------------------------------------- key points


def group_keypoints(landmark_id: np.ndarray, vlp_xy: np.ndarray, slam_xy: np.ndarray,
                    paired: np.ndarray | None = None) -> tuple[KeyPoint, ...]:
    """One key point per landmark: median VLP and SLAM positions, count and spread.

    Parameters
    ----------
    landmark_id : ndarray of shape (N,), str
    vlp_xy : ndarray of shape (N, 2)
        VLP positions, world frame, metres.
    slam_xy : ndarray of shape (N, 2)
        SLAM positions at the same times, SLAM frame, metres.
    paired : ndarray of shape (N,), bool, optional
        Observations to use (default all).

    Returns
    -------
    tuple of KeyPoint
        Sorted by landmark id (numerically where ids are numbers); landmarks
        without a paired observation are absent.
    """
    ids = np.asarray(landmark_id).astype(str)
    use = np.ones(ids.size, dtype=bool) if paired is None else np.asarray(paired, dtype=bool)
    vxy, sxy = np.asarray(vlp_xy, dtype=float)[use], np.asarray(slam_xy, dtype=float)[use]
    ids = ids[use]
    names, inverse = np.unique(ids, return_inverse=True)
    out: list[KeyPoint] = []
    for k, name in enumerate(names):          # one iteration per landmark, not per sample
        sel = inverse == k
        vc, sc = np.median(vxy[sel], axis=0), np.median(sxy[sel], axis=0)
        out.append(KeyPoint(
            landmark=str(name), n=int(sel.sum()),
            vlp_xy=(float(vc[0]), float(vc[1])), slam_xy=(float(sc[0]), float(sc[1])),
            spread_m=float(np.median(np.hypot(*(sxy[sel] - sc).T))),
            vlp_spread_m=float(np.median(np.hypot(*(vxy[sel] - vc).T)))))
    return tuple(sorted(out, key=lambda kp: _id_sort_key(kp.landmark)))


def _id_sort_key(value: str) -> tuple[int, float, str]:
    try:
        return (0, float(value), value)
    except ValueError:
        return (1, 0.0, value)


def layout_keypoints(marks_px: np.ndarray, offsets_world: np.ndarray,
                     world_to_layout: np.ndarray) -> np.ndarray:
    """Layout key points: each landmark's mark plus the robot's offset at the plan's local scale.

    Parameters
    ----------
    marks_px : ndarray of shape (K, 2)
        Landmark marks on the floor plan, layout pixels (u, v).
    offsets_world : ndarray of shape (K, 2)
        Robot position minus the light's position, world frame, metres.
    world_to_layout : ndarray of shape (2, 2)
        Local linear map from world metres to layout pixels (the plan's scale
        and orientation near the landmarks; v points down, so it has a negative
        determinant).

    Returns
    -------
    ndarray of shape (K, 2)
        Layout pixels.
    """
    marks = np.asarray(marks_px, dtype=float)
    return marks + np.asarray(offsets_world, dtype=float) @ np.asarray(world_to_layout, dtype=float).T
