"""``mapcal bag-info``: storage, time span, topics and tf edges of a bag (DESIGN 4.8)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from mapcal.bags.reader import open_bag
from mapcal.bags.tf import TF_TOPICS, TF_TYPES, read_tf, tf_edge_counts

NS = 1_000_000_000


def bag_info(path: str | os.PathLike[str],
             msg_defs: Sequence[str | os.PathLike[str]] = ()) -> dict[str, Any]:
    """What a bag holds, as the ``bag-info --json`` object.

    Parameters
    ----------
    path : path-like
        ROS 1 ``.bag``, ROS 2 folder, ``.db3`` or ``.mcap``.
    msg_defs : sequence of path-like
        ``.msg`` files or folders for types the bag does not define.

    Returns
    -------
    dict
        ``path``, ``storage`` (rosbag1 | sqlite3 | mcap), ``start``, ``end``,
        ``duration_s`` (the bag's receive times, seconds, as ``ros2 bag info``
        and ``rosbag info`` report them), ``topics`` (``name``, ``type``,
        ``count``), ``tf`` (``parent``, ``child``, ``count``, ``static``, and
        ``start`` / ``end``: the span of the edge's header stamps in seconds,
        the clock the streams use; frames from the transforms' headers), and
        beyond DESIGN 4.8: ``cannot_decode``, the topics whose type the bag does
        not define (listed, not decoded), and ``embedded_definitions``.

    Raises
    ------
    BagError
        Not a bag, damaged or unreadable.
    """
    with open_bag(path, msg_defs) as bag:
        topics = bag.topics()
        tf_decodable = any(t.decodable for t in topics
                           if t.name in TF_TOPICS and t.type in TF_TYPES)
        tf = tf_edge_counts(read_tf(bag)) if tf_decodable else []
        start, end = bag.start_ns, bag.end_ns
        return {
            "path": str(path),
            "storage": bag.storage,
            "start": start / NS,
            "end": end / NS,
            "duration_s": (end - start) / NS,
            "topics": [{"name": t.name, "type": t.type, "count": t.count} for t in topics],
            "tf": tf,
            "cannot_decode": [t.name for t in topics if not t.decodable],
            "embedded_definitions": bag.embedded_definitions,
        }


def format_bag_info(info: dict[str, Any]) -> list[str]:
    """``bag-info``'s text lines (the same facts as the JSON object)."""
    lines = [f"path:      {info['path']}",
             f"storage:   {info['storage']}",
             f"time:      {info['start']:.3f} ... {info['end']:.3f} s (bag receive times), "
             f"{info['duration_s']:.1f} s",
             f"topics:    {len(info['topics'])}"]
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    for t in info["topics"]:
        lines.append(f"  {t['name']:<{width}}  {t['count']:>8}  {t['type']}")
    if info["tf"]:
        lines.append(f"tf edges:  {len(info['tf'])} (parent -> child, transforms, header "
                     "stamps)")
        for e in info["tf"]:
            span = ("(static)" if e["static"]
                    else f"stamps {e['start']:.3f} ... {e['end']:.3f} s")
            lines.append(f"  {e['parent']} -> {e['child']}  {e['count']}  {span}")
    else:
        lines.append("tf edges:  none")
    if not info["embedded_definitions"]:
        lines.append("definitions: none in the bag; decoded with the ROS 2 Humble standard types "
                     "(and --msg-def files)")
    if info["cannot_decode"]:
        lines.append(f"cannot decode (type not defined in the bag; pass --msg-def): "
                     f"{', '.join(info['cannot_decode'])}")
    return lines
