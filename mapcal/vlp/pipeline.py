"""The whole job of ``mapcal vlp``: frames -> decoded LEDs -> robot positions (DESIGN.md 4.10).

For each frame: find bright blobs, take each blob's stripe-free region, decode
the LED's id from the stripes (or answer unknown), fit its outline in rectified
coordinates and turn it into the robot base position. The fix is stamped with
the exposure time of the outline's mean row (``t0 + row * row_time_s``).

Yaw: from ``tilt.csv`` when given. Without it the robot is taken as level and
the yaw comes from the LED geometry where a frame shows two or more decoded
LEDs (the direction between them); a frame with a single LED cannot give the
yaw (a circle looks the same from every heading) and is counted, not guessed.

IDs across frames (with an attitude only): a blob that decoding leaves unknown
takes the id of an LED decoded in a nearby frame when it is where that LED must
be and no other LED can be (:mod:`~mapcal.vlp.track`, :func:`apply_tracking`).
"""

from __future__ import annotations

import math
import os
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import numpy as np

from mapcal.atomic import write_output_file
from mapcal.errors import InputError
from mapcal.vlp.bagframes import (
    BagFrame,
    decode_bag_frame,
    has_one_imu,
    is_bag,
    iter_bag_frames,
    read_bag_tilt,
)
from mapcal.vlp.camera import CameraModel, read_camera, rpy_matrix
from mapcal.vlp.decode import DecodeParams, decode, row_signal
from mapcal.vlp.detect import edge_points, estimate_background, find_blobs, led_region
from mapcal.vlp.frames import list_frames, read_frame
from mapcal.vlp.leds import Led, longest_off_run_s, read_leds
from mapcal.vlp.pose import CameraFix, PoseParams, locate_camera
from mapcal.vlp.tilt import Tilt, read_tilt
from mapcal.vlp.track import Anchors, PendingBlob, TrackParams, identify_by_track

_T = TypeVar("_T")

#: Attitude source: times (N,) -> roll, pitch, yaw (N, 3); None = level robot, yaw unknown.
AttitudeFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class VlpOptions:
    """Settings of :func:`locate_frame` and :func:`run_vlp`.

    Attributes
    ----------
    decode : DecodeParams
    pose : PoseParams
    tilt_max_gap_s : float
        Each fix needs tilt samples within this many seconds before and after it.
    track : TrackParams
        Carrying ids across frames (``max_dt_s`` 0: off).
    workers : int
        Frames processed in parallel (threads; OpenCV and numpy release the GIL).
    seed : int
        RANSAC seed (results are reproducible).
    """

    decode: DecodeParams = field(default_factory=DecodeParams)
    pose: PoseParams = field(default_factory=PoseParams)
    tilt_max_gap_s: float = 0.1
    track: TrackParams = field(default_factory=TrackParams)
    workers: int = 2
    seed: int = 0


@dataclass(frozen=True)
class Fix:
    """One decoded LED in one frame.

    Attributes
    ----------
    t : float
        Exposure time of the LED's rows, seconds (frame clock).
    landmark_id : str
    base_xyz : ndarray of shape (3,)
        Robot base position, world frame, metres.
    frame_t : float
        The frame's row-0 time.
    score : float
        Decoding correlation (0 for a tracked id).
    detail : CameraFix
    tracked : bool
        The id was carried from nearby frames (:mod:`~mapcal.vlp.track`), not decoded.
    """

    t: float
    landmark_id: str
    base_xyz: np.ndarray
    frame_t: float
    score: float
    detail: CameraFix
    tracked: bool = False


@dataclass
class FrameResult:
    """What one frame gave: fixes, counts of blobs by outcome, and the unknown blobs.

    ``pending`` holds the blobs decoding left unknown (with an outline to fit and an
    attitude), for :func:`apply_tracking`.
    """

    fixes: list[Fix]
    counts: Counter[str]
    pending: list[PendingBlob] = field(default_factory=list)


@dataclass(frozen=True)
class VlpRun:
    """Result of :func:`run_vlp`.

    Attributes
    ----------
    fixes : list of Fix
        Time order.
    n_frames : int
    n_frames_without_fix : int
        Frames in which no LED was decoded and located.
    counts : Counter
        Blobs by outcome: ``decoded``, ``tracked`` (id carried from nearby frames),
        ``unknown: too few rows``, ``unknown: weak match``, ``unknown: ambiguous``,
        ``no fit``, ``duplicate``, ``no yaw``.
    n_ignored_files : int
    tilt_source : str
        Where the attitude came from (tilt.csv, a bag's Imu topic, or none).
    """

    fixes: list[Fix]
    n_frames: int
    n_frames_without_fix: int
    counts: Counter[str]
    n_ignored_files: int = 0
    tilt_source: str = ""


def _close_rows(leds: list[Led], cam: CameraModel) -> int:
    return int(min(400, math.ceil(longest_off_run_s(leds) / cam.row_time_s) + 2))


def check_camera_leds(cam: CameraModel, leds: list[Led]) -> None:
    """Refuse LEDs whose bits span fewer than 2 rows of this camera (stripes unresolvable)."""
    for led in leds:
        p = led.rows_per_bit(cam.row_time_s)
        if p < 2.0:
            raise InputError(
                f"LED {led.id}: a bit spans {p:.2f} rows (1 / (bit_rate_hz {led.bit_rate_hz:g} * "
                f"row_time_s {cam.row_time_s:g})); at least 2 rows are needed to read the "
                "stripes: check bit_rate_hz and row_time_s")


_Region = tuple[int | None, float, np.ndarray, np.ndarray, float, str]


def _decoded_regions(gray: np.ndarray, cam: CameraModel, leds: list[Led],
                     opts: VlpOptions, counts: Counter[str]) -> list[_Region]:
    """(led index or None, score, outline uv, keep mask, mean outline row, unknown reason) of
    every blob with an outline to fit; unknown blobs are counted here."""
    bg = estimate_background(gray)
    close = _close_rows(leds, cam)
    out = []
    for blob in find_blobs(gray, bg, close):
        roi = gray[blob.r0:blob.r1, blob.c0:blob.c1].astype(np.float32)
        region = led_region(roi, bg, close)
        if region is None:
            continue
        rows, sig = row_signal(roi, region.mask)
        mask_rows = np.flatnonzero(region.mask.any(axis=1))
        dec = decode(rows + blob.r0, sig, leds, cam.row_time_s, opts.decode,
                     span_rows=float(mask_rows[-1] - mask_rows[0] + 1))
        if dec.index is None:
            counts[f"unknown: {dec.reason}"] += 1
        uv, keep = edge_points(region.mask, (blob.r0, blob.c0), gray.shape)
        if keep.sum() < 5:
            if dec.index is not None:
                counts["no fit"] += 1
            continue
        out.append((dec.index, dec.score, uv, keep, float(uv[keep, 1].mean()), dec.reason))
    return out


def _yaw_from_pairs(fixes0: list[tuple[Led, CameraFix]]) -> float:
    """Yaw of a level robot from LEDs located with yaw 0 (circular mean over pairs)."""
    angles = []
    for i in range(len(fixes0)):
        for j in range(i + 1, len(fixes0)):
            (a, fa), (b, fb) = fixes0[i], fixes0[j]
            qa, qb = a.world[:2] - fa.camera_xyz[:2], b.world[:2] - fb.camera_xyz[:2]
            dw, dq = b.world[:2] - a.world[:2], qb - qa
            angles.append(math.atan2(dw[1], dw[0]) - math.atan2(dq[1], dq[0]))
    return float(np.angle(np.exp(1j * np.array(angles)).mean()))


def locate_frame(gray: np.ndarray, t0: float, cam: CameraModel, leds: list[Led],
                 attitude: AttitudeFn | None, opts: VlpOptions = VlpOptions(),
                 rng: np.random.Generator | None = None) -> FrameResult:
    """Fixes from one frame.

    Parameters
    ----------
    gray : ndarray of shape (H, W)
        Frame gray levels.
    t0 : float
        Capture time of row 0, seconds.
    cam : CameraModel
    leds : list of Led
    attitude : callable or None
        Times (N,) -> roll, pitch, yaw (N, 3) of base_link in the world; None: level
        robot with the yaw from two or more LEDs.
    opts : VlpOptions
    rng : numpy.random.Generator, optional
        RANSAC randomness (default: seeded from ``opts.seed``).

    Returns
    -------
    FrameResult
    """
    rng = rng if rng is not None else np.random.default_rng(opts.seed)
    counts: Counter[str] = Counter()
    found = _decoded_regions(gray, cam, leds, opts, counts)
    located: list[tuple[int, float, float, np.ndarray, np.ndarray, CameraFix]] = []
    pending: list[PendingBlob] = []
    for idx, score, uv, keep, row, reason in found:
        t = t0 + row * cam.row_time_s
        rpy = attitude(np.array([t]))[0] if attitude is not None else np.zeros(3)
        if idx is None:
            if attitude is not None:
                pending.append(PendingBlob(t, t0, uv, keep, np.asarray(rpy, dtype=float), reason))
            continue
        fix = locate_camera(uv, keep, cam, leds[idx], rpy_matrix(*rpy), rng, opts.pose)
        if fix is None:
            counts["no fit"] += 1
            continue
        located.append((idx, score, t, uv, keep, fix))
    # one row per LED per frame: a LED split by an occluder keeps its best-supported part
    best: dict[int, tuple[int, float, float, np.ndarray, np.ndarray, CameraFix]] = {}
    for item in located:
        if item[0] not in best or item[5].n_inliers > best[item[0]][5].n_inliers:
            if item[0] in best:
                counts["duplicate"] += 1
            best[item[0]] = item
        else:
            counts["duplicate"] += 1
    chosen = sorted(best.values(), key=lambda x: x[2])
    if attitude is None:
        if len(chosen) < 2:
            counts["no yaw"] += len(chosen)
            return FrameResult([], counts)
        yaw = _yaw_from_pairs([(leds[c[0]], c[5]) for c in chosen])
        relocated = []
        for idx, score, t, uv, keep, _ in chosen:
            fix2 = locate_camera(uv, keep, cam, leds[idx], rpy_matrix(0.0, 0.0, yaw), rng,
                                 opts.pose)
            if fix2 is not None:
                relocated.append((idx, score, t, uv, keep, fix2))
            else:
                counts["no fit"] += 1
        chosen = relocated
    fixes = [Fix(t, leds[idx].id, fix.base_xyz, t0, score, fix)
             for idx, score, t, _, _, fix in chosen]
    counts["decoded"] += len(fixes)
    return FrameResult(fixes, counts, pending)


def apply_tracking(results: list[FrameResult], cam: CameraModel, leds: list[Led],
                   opts: VlpOptions = VlpOptions()) -> list[FrameResult]:
    """Give unknown blobs the id of an LED decoded nearby in time, where only it can be.

    Every frame's ``pending`` blobs are offered to
    :func:`mapcal.vlp.track.identify_by_track` with the *decoded* fixes of all
    frames as anchors (tracked ids never anchor others). An identified blob
    becomes a fix with ``tracked=True``; its count moves from ``unknown: ...`` to
    ``tracked``. One row per LED per frame still holds.

    Parameters
    ----------
    results : list of FrameResult
        One per frame, from :func:`locate_frame` with an attitude.
    cam : CameraModel
    leds : list of Led
    opts : VlpOptions
        ``opts.track`` (rules), ``opts.pose``, ``opts.seed``.

    Returns
    -------
    list of FrameResult
        New results (inputs unchanged), ``pending`` emptied.
    """
    index = {led.id: k for k, led in enumerate(leds)}
    anchors = Anchors.from_fixes([(f.t, index[f.landmark_id], f.base_xyz)
                                  for r in results for f in r.fixes if not f.tracked])
    out: list[FrameResult] = []
    for k, r in enumerate(results):
        counts = Counter(r.counts)
        fixes = list(r.fixes)
        have = {index[f.landmark_id] for f in fixes}
        found: dict[int, list[tuple[PendingBlob, CameraFix]]] = {}
        rng = np.random.default_rng([opts.seed, k, 1])
        for blob in r.pending:
            hit = identify_by_track(blob, anchors, cam, leds, have, rng, opts.pose, opts.track)
            if hit is not None:
                found.setdefault(hit[0], []).append((blob, hit[1]))
        for idx, hits in found.items():
            if len(hits) != 1:       # two blobs where one LED must be: neither is taken
                continue
            blob, fix = hits[0]
            fixes.append(Fix(blob.t, leds[idx].id, fix.base_xyz, blob.frame_t, 0.0, fix,
                             tracked=True))
            counts[f"unknown: {blob.reason}"] -= 1
            counts["tracked"] += 1
        out.append(FrameResult(sorted(fixes, key=lambda f: f.t), +counts, []))
    return out


def tilt_attitude(tilt: Tilt, max_gap_s: float) -> AttitudeFn:
    """Attitude function reading ``tilt`` (errors name the uncovered time)."""
    return lambda times: tilt.at(times, max_gap_s)


def _bounded(pool: ThreadPoolExecutor, fn: Callable[[_T], FrameResult], items: Iterable[_T],
             depth: int) -> Iterator[FrameResult]:
    """``pool.map`` that keeps at most ``depth`` items in flight (a bag is streamed, not loaded)."""
    pending: deque[Future[FrameResult]] = deque()
    for item in items:
        pending.append(pool.submit(fn, item))
        if len(pending) >= depth:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


def run_vlp(frames_path: str | os.PathLike[str], camera_path: str | os.PathLike[str],
            leds_path: str | os.PathLike[str], tilt_path: str | os.PathLike[str] | None = None,
            opts: VlpOptions = VlpOptions(), *, image_topic: str | None = None,
            imu_topic: str | None = None) -> VlpRun:
    """Robot positions from ceiling-camera frames (the whole ``mapcal vlp`` job).

    Parameters
    ----------
    frames_path : path-like
        Folder of ``<t>.png`` frames, or a ROS 1 / ROS 2 bag with an image topic.
    camera_path, leds_path : path-like
        ``camera.yaml`` and ``leds.yaml`` (docs/formats.md).
    tilt_path : path-like, optional
        ``tilt.csv``. Without it, a bag's ``sensor_msgs/Imu`` orientation is used
        (``imu_topic``, or the bag's only Imu topic); otherwise the robot is level
        and the yaw must come from frames showing two or more LEDs.
    opts : VlpOptions
    image_topic, imu_topic : str, optional
        Bag topics (default: the only one of its type).

    Returns
    -------
    VlpRun

    Raises
    ------
    InputError
        Bad camera, LED, tilt, frame or bag input; tilt not covering a frame; no
        yaw obtainable without tilt.
    """
    cam = read_camera(camera_path)
    leds = read_leds(leds_path)
    check_camera_leds(cam, leds)
    bag = is_bag(frames_path)
    span = cam.height * cam.row_time_s
    tilt: Tilt | None = read_tilt(tilt_path) if tilt_path is not None else None
    tilt_source = str(tilt_path) if tilt_path is not None else "none (level robot)"
    if tilt is None and bag and (imu_topic is not None or has_one_imu(frames_path)):
        tilt = read_bag_tilt(frames_path, imu_topic)
        tilt_source = tilt.path
    attitude = tilt_attitude(tilt, opts.tilt_max_gap_s) if tilt is not None else None

    def locate(k: int, t: float, gray: np.ndarray) -> FrameResult:
        if tilt is not None:
            tilt.at(np.array([t, t + span]), opts.tilt_max_gap_s)   # whole frame covered
        return locate_frame(gray, t, cam, leds, attitude, opts,
                            np.random.default_rng([opts.seed, k]))

    n_ignored = 0
    workers = max(1, opts.workers)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        if bag:
            where = f"{frames_path}"

            def one_bag(item: BagFrame) -> FrameResult:
                t, gray = decode_bag_frame(item, cam, where)
                return locate(item.index, t, gray)

            results = list(_bounded(pool, one_bag, iter_bag_frames(frames_path, image_topic),
                                    2 * workers))
        else:
            frames = list_frames(frames_path)
            n_ignored = frames.n_ignored
            if tilt is not None:   # every frame covered, checked before any work
                tilt.at(frames.t, opts.tilt_max_gap_s)
                tilt.at(frames.t + span, opts.tilt_max_gap_s)

            def one_file(k: int) -> FrameResult:
                return locate(k, float(frames.t[k]), read_frame(frames.paths[k], cam))

            results = list(_bounded(pool, one_file, range(len(frames.t)), 2 * workers))
    if attitude is not None and opts.track.max_dt_s > 0:
        results = apply_tracking(results, cam, leds, opts)
    fixes = sorted((f for r in results for f in r.fixes), key=lambda f: (f.t, f.landmark_id))
    counts: Counter[str] = Counter()
    for r in results:
        counts.update(r.counts)
    if not results:
        raise InputError(f"--frames {frames_path}: the image topic has no messages")
    if attitude is None and not fixes and counts["no yaw"]:
        raise InputError(
            f"--frames {frames_path}: without --tilt the yaw must come from frames showing two or "
            f"more LEDs, but {counts['no yaw']} decoded LED(s) were each alone in their frame (a "
            "circular LED looks the same from every heading); pass --tilt tilt.csv with the "
            "robot's roll, pitch and yaw")
    return VlpRun(fixes, len(results), sum(1 for r in results if not r.fixes), counts,
                  n_ignored, tilt_source)


def vlp_csv(fixes: list[Fix]) -> bytes:
    """The VLP stream (DESIGN.md 4.3/4.10): ``t,landmark_id,x,y,z``, one row per fix."""
    lines = ["t,landmark_id,x,y,z"]
    lines += [f"{f.t:.6f},{f.landmark_id},"
              + ",".join(f"{round(float(v), 4) + 0.0:.4f}" for v in f.base_xyz) for f in fixes]
    return ("\n".join(lines) + "\n").encode("utf-8")


def write_vlp_csv(fixes: list[Fix], out: str | os.PathLike[str]) -> Path:
    """Write :func:`vlp_csv` atomically to ``out``, creating its missing folders."""
    return write_output_file(out, vlp_csv(fixes))
