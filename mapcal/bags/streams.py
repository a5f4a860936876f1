"""The VLP and SLAM streams of DESIGN 4.8 from a bag, as calibrate uses them.

- SLAM: a pose topic (``--slam-topic``: PoseStamped, PoseWithCovarianceStamped,
  Odometry) or the ``/tf`` chain ``--slam-frames PARENT,CHILD`` (default
  ``map,base_link``; ``base_footprint`` when the bag has no ``base_link``),
  sampled at the stamps of the chain's most frequent dynamic edge where no
  edge would extrapolate.
- VLP: ``--vlp-topic`` (default: the one topic whose name contains ``vlp``).
  PointStamped / PoseStamped / PoseWithCovarianceStamped give a world-frame
  position and the landmark is the layout landmark nearest to it within
  ``--vlp-radius``; any other type needs ``--vlp-fields
  landmark_id=PATH,x=PATH,y=PATH`` (dotted field paths).

Times are header stamps as int64 nanoseconds until they become float seconds
in the returned streams; receive times are never used.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.bags.reader import Bag, open_bag, stamp_ns, strip_frame
from mapcal.bags.tf import TfBuffer, TfCollector, yaw_of
from mapcal.errors import BagError, InputError, short_repr
from mapcal.keypoints import SlamTrajectory, VlpObservations
from mapcal.layout import normalise_id

#: Pose types a SLAM topic may have, and where the pose is in each.
SLAM_TYPES: dict[str, str] = {
    "geometry_msgs/msg/PoseStamped": "pose",
    "geometry_msgs/msg/PoseWithCovarianceStamped": "pose.pose",
    "nav_msgs/msg/Odometry": "pose.pose",
}
#: Position types a VLP topic may have (landmark = nearest layout landmark), and the position.
VLP_POSITION_TYPES: dict[str, str] = {
    "geometry_msgs/msg/PointStamped": "point",
    "geometry_msgs/msg/PoseStamped": "pose.position",
    "geometry_msgs/msg/PoseWithCovarianceStamped": "pose.pose.position",
}
VLP_FIELD_KEYS = ("landmark_id", "x", "y")
NS = 1_000_000_000
#: ROS base types of a number field (``--vlp-fields x=``, ``y=``, ``t=`` in seconds).
NUMBER_TYPES = frozenset({"int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
                          "float32", "float64"})
#: ROS base types of an id field (``--vlp-fields landmark_id=``): integers and text.
ID_TYPES = NUMBER_TYPES | {"byte", "char", "string", "wstring"}
#: Message types a ``t=`` field may have besides a number of seconds.
TIME_TYPES = frozenset({"builtin_interfaces/msg/Time", "std_msgs/msg/Header"})
_FIELD_NEEDS = {
    "landmark_id": "one integer or text value per message",
    "x": "one number per message (an integer or float field)",
    "y": "one number per message (an integer or float field)",
    "t": "one time per message (builtin_interfaces/Time, a std_msgs/Header or seconds as a number)",
}


@dataclass(frozen=True)
class BagStreamOptions:
    """Where the streams are in a bag (the ``--vlp-topic`` ... ``--msg-def`` options).

    Attributes
    ----------
    vlp_topic : str or None
        None: the one topic whose name contains ``vlp`` (case ignored).
    vlp_fields : tuple of (str, str) pairs
        ``landmark_id``, ``x``, ``y`` (optional ``t``) -> dotted field path; empty
        for the geometry types.
    vlp_radius : float
        Largest distance from a VLP position to the landmark it is assigned, metres.
    slam_topic : str or None
        A pose topic; None: the ``/tf`` chain.
    slam_frames : tuple of 2 str or None
        ``(parent, child)`` of the chain; None: ``map`` and ``base_link``
        (``base_footprint`` when there is no ``base_link``).
    transform_tolerance : float
        Seconds by which the localiser future-dates its ``parent -> ...`` edge
        (AMCL's ``transform_tolerance``); those stamps are moved back by it.
    msg_defs : tuple of Path
        ``.msg`` files or folders for types the bag does not define.
    """

    vlp_topic: str | None = None
    vlp_fields: tuple[tuple[str, str], ...] = ()
    vlp_radius: float = 2.0
    slam_topic: str | None = None
    slam_frames: tuple[str, str] | None = None
    transform_tolerance: float = 0.0
    msg_defs: tuple[Path, ...] = field(default=())

    def __post_init__(self) -> None:
        if not (math.isfinite(self.vlp_radius) and self.vlp_radius > 0):
            raise InputError(f"--vlp-radius must be a distance in metres > 0, got {self.vlp_radius}")
        if not (math.isfinite(self.transform_tolerance) and abs(self.transform_tolerance) < 60):
            raise InputError("--transform-tolerance must be a number of seconds below 60, got "
                             f"{self.transform_tolerance}")
        keys = [k for k, _ in self.vlp_fields]
        if keys:
            missing = [k for k in VLP_FIELD_KEYS if k not in keys]
            unknown = [k for k in keys if k not in (*VLP_FIELD_KEYS, "t")]
            if missing or unknown:
                raise InputError(f"--vlp-fields needs landmark_id=PATH,x=PATH,y=PATH (optional "
                                 f"t=PATH); missing {missing or 'none'}, unknown {unknown or 'none'}")


class VlpNeedsOptionError(BagError):
    """The VLP topic cannot give landmark ids without an option that was not given.

    A position-only topic without layout landmarks, or a custom type without
    ``--vlp-fields``; ``read_bag_streams(vlp="optional")`` skips the stream instead.
    """


@dataclass(frozen=True)
class BagStreams:
    """Streams read from a bag.

    Attributes
    ----------
    vlp : VlpObservations or None
        None when no VLP stream was asked for (or, for export, none was found).
    slam : SlamTrajectory or None
    vlp_source, slam_source : str
        Where each came from, for reports (``topic /vlp (PointStamped)``, ``tf map -> base_link``).
    notes : tuple of str
        Facts worth reporting (dropped observations, tf-tree repairs, extrapolation).
    vlp_skipped : str
        Why a VLP topic that was named or found was not read (``vlp="optional"``
        only: it needs ``--layout`` or ``--vlp-fields``); empty otherwise.
    """

    vlp: VlpObservations | None
    slam: SlamTrajectory | None
    vlp_source: str = ""
    slam_source: str = ""
    notes: tuple[str, ...] = ()
    vlp_skipped: str = ""


def parse_vlp_fields(text: str) -> tuple[tuple[str, str], ...]:
    """``landmark_id=led_id,x=pose.position.x,y=pose.position.y`` -> pairs (validated later)."""
    pairs = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        key, sep, path = part.partition("=")
        if not sep or not key.strip() or not path.strip():
            raise InputError(f"--vlp-fields {text!r}: expected KEY=PATH items separated by ',', "
                             f"got {part!r}")
        pairs.append((key.strip(), path.strip()))
    return tuple(pairs)


def parse_slam_frames(text: str) -> tuple[str, str]:
    """``map,base_link`` -> ``("map", "base_link")``."""
    parts = [strip_frame(p.strip()) for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise InputError(f"--slam-frames expects PARENT,CHILD (e.g. map,base_link), got {text!r}")
    return parts[0], parts[1]


# --------------------------------------------------------------------------- helpers


def _getter(path: str, topic: str, msgtype: str) -> Callable[[Any], Any]:
    names = path.split(".")

    def get(msg: Any) -> Any:
        value = msg
        for k, name in enumerate(names):
            try:
                value = getattr(value, name)
            except AttributeError:
                fields = [f for f in getattr(value, "__dataclass_fields__", {})
                          if not f.startswith("_")]
                where = f"'{'.'.join(names[:k])}'" if k else "the message"
                raise BagError(f"topic {topic} ({msgtype}) has no field '{path}': {where} has "
                               f"fields {', '.join(fields) or 'none'}; check --vlp-fields") from None
        return value
    return get


def _type_text(nodetype: int, desc: Any) -> str:
    """A rosbags field type as ROS writes it: ``float64``, ``float32[]``, ``float64[9]``, ``pkg/msg/T``."""
    from rosbags.interfaces import Nodetype

    if nodetype == Nodetype.NAME:
        return str(desc)
    if nodetype == Nodetype.BASE:
        name, bound = desc
        return f"{name}<={bound}" if bound else str(name)
    (inner_type, inner_desc), length = desc
    inner = _type_text(inner_type, inner_desc)
    if nodetype == Nodetype.ARRAY:
        return f"{inner}[{length}]"
    return f"{inner}[<={length}]" if length else f"{inner}[]"


def check_field(typestore: Any, msgtype: str, key: str, path: str, topic: str) -> str:
    """Check that the dotted field ``path`` of ``msgtype`` can be the VLP value ``key``.

    Parameters
    ----------
    typestore : rosbags Typestore
        The bag's types (embedded definitions, standard types, ``--msg-def``).
    msgtype : str
        Message type of the VLP topic (``pkg/msg/Name``), defined in ``typestore``.
    key : {"landmark_id", "x", "y", "t"}
        ``landmark_id``: one integer or text value; ``x`` / ``y`` (metres): one
        number; ``t``: a Time, a Header or a number of seconds.
    path : str
        Dotted field path (``pose.position.x``).
    topic : str
        For the message.

    Returns
    -------
    str
        The field's ROS type (``float64``, ``string``, ``builtin_interfaces/msg/Time``).

    Raises
    ------
    BagError
        No such field, a path through a value that has no fields, or a field of
        the wrong kind: an array or sequence, a nested message, a bool, text for
        a number (the message names the field and its type).
    """
    from rosbags.interfaces import Nodetype

    names = path.split(".")
    accepted = ID_TYPES if key == "landmark_id" else NUMBER_TYPES   # base types of the value
    current = msgtype
    for k, name in enumerate(names):
        fields = dict(typestore.fielddefs[current][1])
        if name not in fields:
            where = f"'{'.'.join(names[:k])}'" if k else "the message"
            raise BagError(f"topic {topic} ({msgtype}) has no field '{path}': {where} has fields "
                           f"{', '.join(fields) or 'none'}; check --vlp-fields {key}=")
        nodetype, desc = fields[name]
        text = _type_text(nodetype, desc)
        if k < len(names) - 1:
            if nodetype != Nodetype.NAME:
                raise BagError(f"--vlp-fields {key}={path}: field '{'.'.join(names[:k + 1])}' of "
                               f"{topic} ({msgtype}) is {text}, which has no fields")
            current = desc
            continue
        if nodetype == Nodetype.BASE and desc[0] in accepted:
            return text
        if key == "t" and nodetype == Nodetype.NAME and desc in TIME_TYPES:
            return text
        if nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            what = f"{text} (a list of values, not one)"
        elif nodetype == Nodetype.NAME:
            sub = typestore.fielddefs[desc][1]
            fits = [f for f, (nt, d) in sub if nt == Nodetype.BASE and d[0] in accepted]
            what = (f"a {text} message, not one value (its fields: {', '.join(f for f, _ in sub)}"
                    + (f"; e.g. {key}={path}.{fits[0]})" if fits else ")"))
        else:
            what = text
        raise BagError(f"--vlp-fields {key}={path}: field '{path}' of {topic} ({msgtype}) is "
                       f"{what}; {key} needs {_FIELD_NEEDS[key]}")
    raise AssertionError("unreachable: a field path has at least one name")


def _as_ns(value: Any, what: str) -> int:
    """A Time message or float seconds as nanoseconds."""
    if hasattr(value, "sec") and hasattr(value, "nanosec"):
        return int(value.sec) * NS + int(value.nanosec)
    if hasattr(value, "stamp"):
        return stamp_ns(value)
    try:
        return int(round(float(value) * NS))
    except (TypeError, ValueError):
        raise BagError(f"{what}: expected a time (builtin_interfaces/Time or seconds), got "
                       f"{short_repr(value)}") from None


def _seconds(t_ns: np.ndarray) -> np.ndarray:
    return np.asarray(t_ns, dtype=np.int64).astype(float) / NS


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a)
    out.setflags(write=False)
    return out


def _trajectory(t_ns: np.ndarray, pose: np.ndarray, path: Path) -> SlamTrajectory:
    """Sorted, repeated stamps dropped (first kept), as read_slam_poses does."""
    order = np.argsort(t_ns, kind="stable")
    n_reordered = int(np.count_nonzero(t_ns[1:] < np.maximum.accumulate(t_ns)[:-1])) \
        if t_ns.size > 1 else 0
    t_ns, pose = t_ns[order], pose[order]
    keep = np.concatenate([[True], np.diff(t_ns) > 0])
    return SlamTrajectory(t=_frozen(_seconds(t_ns[keep])), pose=_frozen(pose[keep]), path=path,
                          n_reordered=n_reordered, n_duplicates=int(keep.size - keep.sum()))


def _observations(t_ns: np.ndarray, ids: np.ndarray, xy: np.ndarray, path: Path) -> VlpObservations:
    """Sorted, a repeated (stamp, landmark) dropped, as read_vlp_csv does."""
    order = np.argsort(t_ns, kind="stable")
    n_reordered = int(np.count_nonzero(t_ns[1:] < np.maximum.accumulate(t_ns)[:-1])) \
        if t_ns.size > 1 else 0
    t_ns, ids, xy = t_ns[order], ids[order], xy[order]
    _, codes = np.unique(ids.astype(str), return_inverse=True)
    _, first = np.unique(np.column_stack([t_ns, codes.astype(np.int64)]), axis=0, return_index=True)
    keep = np.zeros(t_ns.size, bool)
    keep[first] = True
    return VlpObservations(t=_frozen(_seconds(t_ns[keep])), landmark_id=_frozen(ids[keep].astype(str)),
                           xy=_frozen(xy[keep]), path=path, n_reordered=n_reordered,
                           n_duplicates=int(keep.size - keep.sum()))


def _describe_topics(bag: Bag) -> str:
    return ", ".join(f"{t.name} ({t.type.replace('/msg/', '/')})" for t in bag.topics()) or "none"


# --------------------------------------------------------------------------- SLAM


class _SlamTopicReader:
    """The SLAM stream from a pose topic, message by message."""

    def __init__(self, bag: Bag, topic: str) -> None:
        self.bag, self.topic = bag, topic
        self.connections = bag.connections(topic)
        if not self.connections:
            raise BagError(f"{bag.path}: no topic {topic} (--slam-topic); topics: "
                           f"{_describe_topics(bag)}")
        self.kinds = {c.msgtype for c in self.connections}
        bad = self.kinds - set(SLAM_TYPES)
        if bad:
            raise BagError(f"{bag.path}: --slam-topic {topic} has type {', '.join(sorted(bad))}; "
                           f"supported: {', '.join(t.replace('/msg/', '/') for t in SLAM_TYPES)}")
        self.t: list[int] = []
        self.vals: list[tuple[float, ...]] = []
        self.frames: set[str] = set()

    def add(self, conn: Any, msg: Any) -> None:
        pose = msg.pose if SLAM_TYPES[conn.msgtype] == "pose" else msg.pose.pose
        self.t.append(stamp_ns(msg.header))
        self.frames.add(strip_frame(msg.header.frame_id))
        p, q = pose.position, pose.orientation
        self.vals.append((p.x, p.y, q.x, q.y, q.z, q.w))

    def finish(self) -> tuple[SlamTrajectory, str, list[str]]:
        bag, topic = self.bag, self.topic
        if not self.t:
            raise BagError(f"{bag.path}: --slam-topic {topic} has no messages")
        v = np.asarray(self.vals, dtype=float)
        norm = np.linalg.norm(v[:, 2:], axis=1)
        if not np.isfinite(v).all() or (norm < 1e-9).any():
            raise BagError(f"{bag.path}: --slam-topic {topic}: a pose has a non-finite position "
                           "or a zero-length quaternion")
        yaw = yaw_of(v[:, 2:] / norm[:, None])
        traj = _trajectory(np.asarray(self.t, dtype=np.int64), np.column_stack([v[:, :2], yaw]),
                           bag.path)
        frame = ", ".join(f or "''" for f in sorted(self.frames))
        notes = []
        off = np.abs(norm - 1.0) > 1e-3
        if off.any():
            notes.append(f"{int(off.sum())} of {norm.size} orientations on {topic} are not unit "
                         f"quaternions (length {norm.min():.3g}...{norm.max():.3g}): normalised")
        if "" in self.frames:
            notes.append(f"poses on {topic} have an empty header.frame_id: taken as the SLAM map "
                         "frame")
        if len(self.frames) > 1:
            notes.append(f"poses on {topic} name several frames ({frame}): all taken as one frame")
        kind = min(self.kinds).rsplit("/", 1)[-1]
        return traj, f"topic {topic} ({kind}, frame {frame})", notes


def _default_frames(frames: set[str]) -> tuple[str, str]:
    child = "base_link" if "base_link" in frames or "base_footprint" not in frames else "base_footprint"
    return "map", child


def _slam_from_tf(bag: Bag, buf: TfBuffer, opt: BagStreamOptions
                  ) -> tuple[SlamTrajectory, str, list[str]]:
    if not buf.edges:
        raise BagError(f"{bag.path}: no /tf or /tf_static transforms; name a pose topic with "
                       f"--slam-topic (topics: {_describe_topics(bag)})")
    parent, child = opt.slam_frames or _default_frames(buf.frames())
    notes = list(buf.notes)
    if opt.transform_tolerance:
        buf = buf.postdated(parent, int(round(opt.transform_tolerance * NS)))
        notes.append(f"tf edges out of {parent} moved {opt.transform_tolerance:g} s earlier "
                     "(--transform-tolerance)")
    t = buf.sample_times(parent, child)
    xyz, quat, valid = buf.lookup(parent, child, t)
    if not valid.any():
        down_t, down_s = buf.chain(parent, child)
        spans = "; ".join(f"{e.parent} -> {e.child} {e.t_ns[0] / NS:.3f}...{e.t_ns[-1] / NS:.3f} s"
                          for e in (*down_t, *down_s) if not e.static)
        raise BagError(f"{bag.path}: the tf edges of {parent} -> {child} never overlap in time "
                       f"({spans}); no pose can be composed without extrapolating")
    if not valid.all():
        notes.append(f"{int((~valid).sum())} of {valid.size} tf samples of {parent} -> {child} "
                     "would need extrapolation (outside another edge's time span): not used")
    pose = np.column_stack([xyz[valid, :2], yaw_of(quat[valid])])
    return _trajectory(t[valid], pose, bag.path), f"tf {parent} -> {child}", notes


# --------------------------------------------------------------------------- VLP


def find_vlp_topic(bag: Bag, required: bool) -> str | None:
    """The one topic whose name contains ``vlp`` (case ignored).

    Raises
    ------
    BagError
        Several such topics, or none when ``required`` (the message lists the candidates).
    """
    found = [t.name for t in bag.topics() if "vlp" in t.name.lower()]
    if len(found) == 1:
        return found[0]
    if len(found) > 1:
        raise BagError(f"{bag.path}: several topics could be the VLP stream ({', '.join(found)}); "
                       "choose one with --vlp-topic")
    if required:
        raise BagError(f"{bag.path}: no topic name contains 'vlp'; choose the VLP stream with "
                       f"--vlp-topic among: {_describe_topics(bag)}")
    return None


class _VlpTopicReader:
    """The VLP stream from a topic, message by message."""

    def __init__(self, bag: Bag, topic: str, opt: BagStreamOptions) -> None:
        self.bag, self.topic, self.opt = bag, topic, opt
        self.connections = bag.connections(topic)
        if not self.connections:
            raise BagError(f"{bag.path}: no topic {topic} (--vlp-topic); topics: "
                           f"{_describe_topics(bag)}")
        self.msgtype = self.connections[0].msgtype
        self.fields = dict(opt.vlp_fields)
        if not self.fields and self.msgtype not in VLP_POSITION_TYPES:
            raise VlpNeedsOptionError(
                f"{bag.path}: VLP topic {topic} has type {self.msgtype}; name its fields with "
                "--vlp-fields landmark_id=PATH,x=PATH,y=PATH (supported without: "
                f"{', '.join(t.replace('/msg/', '/') for t in VLP_POSITION_TYPES)})")
        for kind in sorted({c.msgtype for c in self.connections}):
            if self.fields and bag.decodable(kind):   # else reading names the missing definition
                for key, path in self.fields.items():
                    try:
                        check_field(bag.reader.typestore, kind, key, path, topic)
                    except BagError as exc:
                        raise BagError(f"{bag.path}: {exc}") from None
        self.t: list[int] = []
        self.xy: list[tuple[float, float]] = []
        self.raw_ids: list[Any] = []
        f, kind = self.fields, self.msgtype
        if f:
            self.get_id, self.get_x, self.get_y = (_getter(f[k], topic, kind) for k in VLP_FIELD_KEYS)
            self.get_t = _getter(f["t"], topic, kind) if "t" in f else None
        else:
            self.get_p = _getter(VLP_POSITION_TYPES[kind], topic, kind)

    def add(self, conn: Any, msg: Any) -> None:
        if self.fields:
            self.t.append(_as_ns(self.get_t(msg), f"topic {self.topic} field {self.fields['t']}")
                          if self.get_t else stamp_ns(msg.header))
            self.xy.append((float(self.get_x(msg)), float(self.get_y(msg))))
            self.raw_ids.append(self.get_id(msg))
        else:
            p = self.get_p(msg)
            self.t.append(stamp_ns(msg.header))
            self.xy.append((p.x, p.y))

    def finish(self, landmarks: Mapping[str, tuple[float, float]] | None
               ) -> tuple[VlpObservations, str, list[str]]:
        bag, topic = self.bag, self.topic
        if not self.t:
            raise BagError(f"{bag.path}: VLP topic {topic} has no messages")
        t_ns = np.asarray(self.t, dtype=np.int64)
        pos = np.asarray(self.xy, dtype=float)
        if not np.isfinite(pos).all():
            raise BagError(f"{bag.path}: VLP topic {topic}: a position is not finite")
        notes: list[str] = []
        if self.fields:
            # one id check per distinct value, on the value itself (not its text: a bool or a
            # container must be refused, not written as 'True' or '[5. 6.]')
            _, first, inverse = np.unique(np.array([repr(v) for v in self.raw_ids]),
                                          return_index=True, return_inverse=True)
            names = np.array([normalise_id(self.raw_ids[i], f"{bag.path}: VLP topic {topic} field "
                                                             f"{self.fields['landmark_id']}")
                              for i in first.tolist()])
            ids = names[inverse.reshape(-1)]
        else:
            ids, keep, note = _nearest_landmark(pos, landmarks, self.opt.vlp_radius, topic)
            t_ns, pos, ids = t_ns[keep], pos[keep], ids[keep]
            if note:
                notes.append(note)
        kind = self.msgtype.rsplit("/", 1)[-1]
        return _observations(t_ns, ids, pos, bag.path), f"topic {topic} ({kind})", notes


def _nearest_landmark(pos: np.ndarray, landmarks: Mapping[str, tuple[float, float]] | None,
                      radius: float, topic: str) -> tuple[np.ndarray, np.ndarray, str]:
    if landmarks is None:
        raise VlpNeedsOptionError(
            f"VLP topic {topic} carries positions only: the landmark of each is the nearest "
            "layout landmark, so it needs --layout L.yaml (landmarks with 'world' coordinates), "
            "or an id field named with --vlp-fields")
    if not landmarks:
        raise BagError(f"VLP topic {topic} carries positions only: the landmark of each is the "
                       "nearest layout landmark, but no landmark of the layout has 'world' "
                       "coordinates; give the landmarks 'world: [x, y, z]' (metres), or name an "
                       "id field with --vlp-fields")
    names = np.array(list(landmarks), dtype=object)
    world = np.asarray(list(landmarks.values()), dtype=float)
    d = np.linalg.norm(pos[:, None, :] - world[None, :, :], axis=2)
    k = d.argmin(axis=1)
    keep = d[np.arange(len(pos)), k] <= radius
    if not keep.any():
        raise BagError(f"no position on VLP topic {topic} lies within --vlp-radius {radius:g} m "
                       f"of a layout landmark ({', '.join(map(str, names))}); check the VLP "
                       "frame and the landmarks' world coordinates")
    note = (f"{int((~keep).sum())} of {keep.size} VLP positions on {topic} are farther than "
            f"--vlp-radius {radius:g} m from every landmark: not used") if not keep.all() else ""
    return names[k].astype(str), keep, note


# --------------------------------------------------------------------------- entry point


def read_bag_streams(path: str | os.PathLike[str], options: BagStreamOptions | None = None, *,
                     landmarks: Mapping[str, tuple[float, float]] | None = None,
                     vlp: str = "required", slam: bool = True) -> BagStreams:
    """Read the VLP and/or SLAM stream of a bag (DESIGN 4.8).

    Parameters
    ----------
    path : path-like
        ROS 1 ``.bag``, ROS 2 folder, ``.db3`` or ``.mcap``.
    options : BagStreamOptions, optional
    landmarks : mapping of str to (x, y), optional
        Layout landmark ids -> world position (metres), for VLP topics that
        carry positions only.
    vlp : {"required", "optional", "no"}
        Whether to read the VLP stream: ``optional`` skips it when no topic is
        named and none contains ``vlp``, and when the topic found (not one named
        with ``vlp_topic``, which must be read) cannot give landmark ids with the
        options given (positions only and ``landmarks`` is None, or a custom type
        without ``vlp_fields``): the reason is then ``BagStreams.vlp_skipped``.
    slam : bool
        Whether to read the SLAM stream.

    Returns
    -------
    BagStreams

    Raises
    ------
    BagError
        Unreadable bag, missing / ambiguous topics, unsupported types, a tf
        chain that does not connect, types without definitions.
    """
    if vlp not in ("required", "optional", "no"):
        raise ValueError(f"vlp must be 'required', 'optional' or 'no', got {vlp!r}")
    opt = options or BagStreamOptions()
    with open_bag(path, opt.msg_defs) as bag:
        notes: list[str] = list(bag.notes)
        vlp_reader, skipped = None, ""
        if vlp != "no":
            topic = opt.vlp_topic or find_vlp_topic(bag, required=vlp == "required")
            try:
                if topic is not None:
                    vlp_reader = _VlpTopicReader(bag, topic, opt)
                    if not vlp_reader.fields and not landmarks:                # before reading
                        _nearest_landmark(np.zeros((0, 2)), landmarks, opt.vlp_radius, topic)
            except VlpNeedsOptionError as exc:
                if vlp == "required" or opt.vlp_topic:   # asked for: refused, not skipped
                    raise
                vlp_reader, skipped = None, str(exc)
        slam_reader = _SlamTopicReader(bag, opt.slam_topic) if slam and opt.slam_topic else None
        tf = TfCollector(bag) if slam and not opt.slam_topic else None
        # one pass over the bag for every stream: each storage reads its chunks once; a topic
        # may feed several streams (the same pose topic named for SLAM and for VLP)
        handlers: dict[int, list[Callable[[Any, Any], None]]] = {}
        for reader in (vlp_reader, slam_reader, tf):
            if reader is not None:
                for c in reader.connections:
                    handlers.setdefault(id(c), []).append(reader.add)
        if vlp_reader is not None and slam_reader is not None \
                and vlp_reader.topic == slam_reader.topic:
            notes.append(f"topic {vlp_reader.topic} feeds both streams: its positions are "
                         "taken as SLAM map poses and as VLP world positions")
        conns = [c for c in bag.reader.connections if id(c) in handlers]
        for conn, msg in bag.messages(conns):
            for add in handlers[id(conn)]:
                add(conn, msg)
        vlp_obs, vlp_src = None, ""
        if vlp_reader is not None:
            vlp_obs, vlp_src, more = vlp_reader.finish(landmarks)
            notes += more
        traj, slam_src = None, ""
        if slam_reader is not None:
            traj, slam_src, more = slam_reader.finish()
            notes += more
        elif tf is not None:
            buf = tf.buffer()
            traj, slam_src, more = _slam_from_tf(bag, buf, opt)
            notes += more
    return BagStreams(vlp_obs, traj, vlp_src, slam_src, tuple(notes), skipped)


def landmark_positions(layout_landmarks: Sequence[Any]) -> dict[str, tuple[float, float]]:
    """Layout landmarks with world coordinates -> ``{id: (x, y)}`` (metres)."""
    return {lm.id: (float(lm.world[0]), float(lm.world[1])) for lm in layout_landmarks
            if lm.world is not None}
