"""A tf buffer over a whole recording: ``/tf`` + ``/tf_static`` edges, composed like tf2.

tf2's ``lookupTransform(target, source, t)`` walks the frame tree from both
frames to their common ancestor and multiplies the edges, each interpolated at
``t`` (translation linear, rotation slerp) between the two samples around it;
a time outside an edge's samples is refused (extrapolation), a static edge
holds at every time. :meth:`TfBuffer.lookup` does the same for a whole array
of times at once: every step is a numpy operation over all times.

Conventions: an edge ``parent -> child`` holds ``T_parent_child``, the pose of
``child`` in ``parent`` (``p_parent = R p_child + t``); quaternions are
``(x, y, z, w)``; stamps are int64 nanoseconds (header stamps). Frame ids lose
ROS 1's leading ``/``.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mapcal.bags.reader import Bag, stamp_ns, strip_frame
from mapcal.errors import BagError

#: Topics and types of the tf tree (ROS 2 and ROS 1 tf2, legacy ROS 1 tf).
TF_TOPICS = {"/tf": False, "/tf_static": True}
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")


@dataclass(frozen=True, eq=False)
class TfEdge:
    """One edge of the tf tree with all its samples.

    Attributes
    ----------
    parent, child : str
        Frame ids (without a leading ``/``).
    static : bool
        From ``/tf_static``: holds at every time (the last sample counts).
    t_ns : ndarray of shape (N,), int64
        Header stamps, strictly increasing.
    xyz : ndarray of shape (N, 3)
        Translation of ``child`` in ``parent``, metres.
    quat : ndarray of shape (N, 4)
        Rotation ``(x, y, z, w)``, unit length.
    n_messages : int
        Transforms read for the edge, repeated stamps included.
    """

    parent: str
    child: str
    static: bool
    t_ns: np.ndarray
    xyz: np.ndarray
    quat: np.ndarray
    n_messages: int = 0

    @property
    def count(self) -> int:
        """Samples of the edge."""
        return int(self.t_ns.size)

    def at(self, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The edge at ``t_ns``: translation (N, 3), rotation (N, 4) and a validity mask (N,).

        Between two samples: linear translation and slerp rotation; at a sample:
        that sample; before the first or after the last: invalid (tf2 refuses
        to extrapolate). A static edge is valid at every time.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        n = self.t_ns.size
        if self.static or n == 1:
            k = np.full(t.shape, n - 1)
            valid = np.ones(t.shape, bool) if self.static else t == self.t_ns[0]
            return self.xyz[k], self.quat[k], valid
        valid = (t >= self.t_ns[0]) & (t <= self.t_ns[-1])
        i = np.clip(np.searchsorted(self.t_ns, t, side="right") - 1, 0, n - 2)
        span = (self.t_ns[i + 1] - self.t_ns[i]).astype(float)
        u = np.clip((t - self.t_ns[i]).astype(float) / span, 0.0, 1.0)
        xyz = self.xyz[i] + u[:, None] * (self.xyz[i + 1] - self.xyz[i])
        return xyz, slerp(self.quat[i], self.quat[i + 1], u), valid


# --------------------------------------------------------------------------- quaternion algebra


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of (N, 4) quaternions ``(x, y, z, w)``."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (N, 3) vectors ``v`` by unit quaternions ``q`` (N, 4)."""
    u, w = q[..., :3], q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (N, 4) at fractions ``u`` (N,).

    Takes the shorter arc (``q1`` flipped when ``q0 · q1 < 0``), as tf2's
    ``tf2::slerp`` does; nearly equal rotations are interpolated linearly and
    renormalised.
    """
    dot = np.einsum("ij,ij->i", q0, q1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    near = theta < 1e-6
    sin_t = np.where(near, 1.0, np.sin(theta))
    w0 = np.where(near, 1.0 - u, np.sin((1.0 - u) * theta) / sin_t)
    w1 = np.where(near, u, np.sin(u * theta) / sin_t)
    out = w0[:, None] * q0 + w1[:, None] * q1
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def yaw_of(quat: np.ndarray) -> np.ndarray:
    """Yaw about +z (radians) of unit quaternions ``(x, y, z, w)``."""
    x, y, z, w = np.moveaxis(quat, -1, 0)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# --------------------------------------------------------------------------- the buffer


@dataclass(frozen=True, eq=False)
class TfBuffer:
    """All tf edges of a recording, one parent per child (a tree, as tf2 requires).

    Attributes
    ----------
    edges : dict of str to TfEdge
        By child frame.
    notes : tuple of str
        What was merged or dropped while building the tree.
    all_edges : tuple of TfEdge
        Every edge read, including those a child's other parent displaced.
    """

    edges: dict[str, TfEdge]
    notes: tuple[str, ...] = ()
    all_edges: tuple[TfEdge, ...] = ()

    def parents(self) -> dict[str, str]:
        """Each child frame's parent."""
        return {c: e.parent for c, e in self.edges.items()}

    def frames(self) -> set[str]:
        """Every frame named by an edge."""
        return set(self.edges) | {e.parent for e in self.edges.values()}

    def describe_frames(self, limit: int = 40) -> str:
        """The frames and their parents, for error messages."""
        roots = sorted(self.frames() - set(self.edges))
        parts = [f"{c} (parent {e.parent})" for c, e in sorted(self.edges.items())]
        parts += [f"{r} (root)" for r in roots]
        more = f", ... {len(parts) - limit} more" if len(parts) > limit else ""
        return ", ".join(parts[:limit]) + more if parts else "none"

    def chain(self, target: str, source: str) -> tuple[list[TfEdge], list[TfEdge]]:
        """Edges from the common ancestor down to ``target`` and down to ``source``.

        Raises
        ------
        BagError
            A frame the tree does not have, or two frames in different trees
            (the message lists the frames that exist and their parents).
        """
        target, source = strip_frame(target), strip_frame(source)
        for frame in (target, source):
            if frame not in self.frames():
                raise BagError(f"the tf tree has no frame '{frame}'; frames in /tf and "
                               f"/tf_static: {self.describe_frames()}; choose --slam-frames "
                               "PARENT,CHILD among them or use --slam-topic")
        up_t, up_s = self._path_to_root(target), self._path_to_root(source)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise BagError(f"the tf frames '{target}' and '{source}' do not connect (roots "
                           f"'{up_t[-1]}' and '{up_s[-1]}'); frames in /tf and /tf_static: "
                           f"{self.describe_frames()}")
        down_t = [self.edges[f] for f in reversed(up_t[:up_t.index(common)])]
        down_s = [self.edges[f] for f in reversed(up_s[:up_s.index(common)])]
        return down_t, down_s

    def _path_to_root(self, frame: str) -> list[str]:
        out = [frame]
        while out[-1] in self.edges and len(out) <= len(self.edges) + 1:
            out.append(self.edges[out[-1]].parent)
        return out

    def lookup(self, target: str, source: str,
               t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T_target_source`` at each time: translation (N, 3), rotation (N, 4), valid (N,).

        The pose of ``source`` in ``target`` (tf2's ``lookupTransform(target,
        source, t)``), composed through every intermediate and static frame;
        ``valid`` is False where any edge would have to extrapolate.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        down_t, down_s = self.chain(target, source)
        xyz_t, q_t, ok_t = self._compose(down_t, t)
        xyz_s, q_s, ok_s = self._compose(down_s, t)
        q_inv = quat_conjugate(q_t)
        xyz = quat_rotate(q_inv, xyz_s - xyz_t)
        return xyz, quat_multiply(q_inv, q_s), ok_t & ok_s

    @staticmethod
    def _compose(edges: Sequence[TfEdge], t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xyz = np.zeros((t.size, 3))
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))
        valid = np.ones(t.size, bool)
        for edge in edges:                      # one step per edge of the chain, not per time
            e_xyz, e_q, e_ok = edge.at(t)
            xyz = xyz + quat_rotate(quat, e_xyz)
            quat = quat_multiply(quat, e_q)
            valid &= e_ok
        return xyz, quat, valid

    def sample_times(self, target: str, source: str) -> np.ndarray:
        """Stamps at which to sample the chain: those of its most frequent dynamic edge (int64 ns).

        Raises
        ------
        BagError
            The chain has only static edges (no motion to sample).
        """
        down_t, down_s = self.chain(target, source)
        dynamic = [e for e in (*down_t, *down_s) if not e.static]
        if not dynamic:
            raise BagError(f"the tf chain {target} -> {source} has only static edges: it holds "
                           "no motion; choose frames joined by /tf (e.g. map,base_link)")
        return max(dynamic, key=lambda e: e.count).t_ns

    def postdated(self, parent: str, delay_ns: int) -> TfBuffer:
        """A buffer whose dynamic edges out of ``parent`` are stamped ``delay_ns`` earlier.

        AMCL (and other localisers) publish ``map -> odom`` stamped
        ``transform_tolerance`` seconds in the future; moving those stamps back
        gives the transform at the time it was computed for.
        """
        if delay_ns == 0:
            return self
        parent = strip_frame(parent)
        edges = {c: (replace(e, t_ns=e.t_ns - np.int64(delay_ns)) if e.parent == parent
                     and not e.static else e) for c, e in self.edges.items()}
        return TfBuffer(edges, self.notes, self.all_edges)


def _edge(parent: str, child: str, static: bool, t: list[int],
          v: Sequence[Sequence[float]]) -> TfEdge:
    t_ns = np.asarray(t, dtype=np.int64)
    vals = np.asarray(v, dtype=float).reshape(-1, 7)
    order = np.argsort(t_ns, kind="stable")
    t_ns, vals = t_ns[order], vals[order]
    keep = np.concatenate([np.diff(t_ns) > 0, [True]])     # repeated stamp: the last one wins
    t_ns, vals = t_ns[keep], vals[keep]
    norm = np.linalg.norm(vals[:, 3:], axis=1, keepdims=True)
    if (norm < 1e-9).any() or not np.isfinite(vals).all():
        raise BagError(f"tf edge {parent} -> {child}: a transform has a zero-length or non-finite "
                       "quaternion or translation")
    return TfEdge(parent, child, static, t_ns, vals[:, :3], vals[:, 3:] / norm, len(t))


class TfCollector:
    """Gathers ``/tf`` and ``/tf_static`` transforms message by message (one pass over a bag).

    ``connections`` are the tf connections of the bag; :meth:`add` takes each
    of their decoded messages; :meth:`buffer` builds the :class:`TfBuffer`.
    """

    def __init__(self, bag: Bag) -> None:
        self.connections = [c for topic in TF_TOPICS for c in bag.connections(topic)
                            if c.msgtype in TF_TYPES]
        self._stamps: dict[tuple[str, str, bool], list[int]] = defaultdict(list)
        self._values: dict[tuple[str, str, bool], list[tuple[float, ...]]] = defaultdict(list)
        # raw (frame_id, child_frame_id, static) -> the edge's two lists: frame ids repeat in
        # every message, so they are stripped and looked up once (this loop runs per transform)
        self._lists: dict[tuple[str, str, bool],
                          tuple[list[int], list[tuple[float, ...]]]] = {}

    def add(self, conn: Any, msg: Any) -> None:
        """Take one decoded TFMessage / tfMessage of ``conn``."""
        static = TF_TOPICS[conn.topic]
        lists = self._lists
        for tr in msg.transforms:
            h = tr.header
            ids = (h.frame_id, tr.child_frame_id, static)
            pair = lists.get(ids)
            if pair is None:
                key = (strip_frame(ids[0]), strip_frame(ids[1]), static)
                pair = lists[ids] = (self._stamps[key], self._values[key])
            pair[0].append(stamp_ns(h))
            r, q = tr.transform.translation, tr.transform.rotation
            pair[1].append((r.x, r.y, r.z, q.x, q.y, q.z, q.w))

    def buffer(self) -> TfBuffer:
        """The tree: one parent per child (the edge with most samples; the others noted)."""
        by_child: dict[str, list[TfEdge]] = defaultdict(list)
        every = [_edge(*key, self._stamps[key], self._values[key]) for key in self._stamps]
        for e in every:
            by_child[e.child].append(e)
        edges: dict[str, TfEdge] = {}
        notes: list[str] = []
        for child, cands in by_child.items():
            best = max(cands, key=lambda e: (e.count, not e.static))
            edges[child] = best
            others = [f"{e.parent} ({'static, ' if e.static else ''}{e.count})" for e in cands
                      if e is not best]
            if others:
                notes.append(f"tf frame {child} has several parents: kept {best.parent} "
                             f"({best.count} transforms), ignored {', '.join(others)}")
        return TfBuffer(edges, tuple(notes), tuple(every))


def read_tf(bag: Bag) -> TfBuffer:
    """Every ``/tf`` and ``/tf_static`` transform of a bag as a :class:`TfBuffer`.

    Several publishers on one topic are read together; ROS 1 legacy
    ``tf/tfMessage`` is read like ``tf2_msgs/TFMessage``. When a child frame
    has several parents (a broken tree), the edge with most samples is kept and
    the others are named in ``notes``.
    """
    collector = TfCollector(bag)
    for conn, msg in bag.messages(collector.connections):
        collector.add(conn, msg)
    return collector.buffer()


def tf_edge_counts(buffer: TfBuffer) -> list[dict[str, object]]:
    """``bag-info``'s ``tf`` list, sorted (static last).

    Per edge read: ``parent``, ``child``, ``count`` (transforms, repeated
    stamps included), ``static`` and ``start`` / ``end``: the first and last
    header stamp, seconds (the recording's clock, not the bag's receive time).
    """
    return [{"parent": e.parent, "child": e.child, "count": e.n_messages, "static": e.static,
             "start": int(e.t_ns[0]) / 10**9, "end": int(e.t_ns[-1]) / 10**9}
            for e in sorted(buffer.all_edges, key=lambda e: (e.static, e.parent, e.child))]
