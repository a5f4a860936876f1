"""The tf buffer against an independent reference (scipy's Rotation / Slerp and 4x4 matrices)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from mapcal.bags.tf import TfBuffer, TfEdge, quat_multiply, slerp
from mapcal.errors import BagError


def _edge(parent: str, child: str, t_ns: np.ndarray, rng: np.random.Generator,
          static: bool = False) -> TfEdge:
    q = Rotation.random(t_ns.size, random_state=rng.integers(1 << 31)).as_quat()
    return TfEdge(parent, child, static, t_ns, rng.normal(0, 2, (t_ns.size, 3)), q, t_ns.size)


def _reference(edge: TfEdge, t: np.ndarray) -> np.ndarray:
    """4x4 matrices of an edge at times t: scipy Slerp + numpy linear interpolation."""
    out = np.tile(np.eye(4), (t.size, 1, 1))
    if edge.static:
        out[:, :3, :3] = Rotation.from_quat(edge.quat[-1]).as_matrix()
        out[:, :3, 3] = edge.xyz[-1]
        return out
    ts = edge.t_ns.astype(float)
    out[:, :3, :3] = Slerp(ts, Rotation.from_quat(edge.quat))(t.astype(float)).as_matrix()
    out[:, :3, 3] = np.column_stack([np.interp(t.astype(float), ts, edge.xyz[:, i]) for i in range(3)])
    return out


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), n_static=st.integers(0, 2))
def test_lookup_matches_matrix_composition(seed: int, n_static: int) -> None:
    """map -> odom -> base_link -> (static) laser ... composed at random times equals matrix products."""
    rng = np.random.default_rng(seed)
    t1 = np.unique(rng.integers(0, 10**10, 30)).astype(np.int64)
    t2 = np.unique(rng.integers(0, 10**10, 50)).astype(np.int64)
    frames = ["map", "odom", "base_link"] + [f"s{k}" for k in range(n_static)]
    edges = [_edge("map", "odom", t1, rng), _edge("odom", "base_link", t2, rng)]
    edges += [_edge(frames[2 + k], frames[3 + k], np.array([5], np.int64), rng, static=True)
              for k in range(n_static)]
    buf = TfBuffer({e.child: e for e in edges})
    t = rng.integers(0, 10**10, 200).astype(np.int64)
    xyz, q, ok = buf.lookup("map", frames[-1], t)
    lo, hi = max(t1[0], t2[0]), min(t1[-1], t2[-1])
    assert np.array_equal(ok, (t >= lo) & (t <= hi))            # extrapolation refused
    ref = np.tile(np.eye(4), (int(ok.sum()), 1, 1))
    for e in edges:
        ref = ref @ _reference(e, t[ok])
    assert np.allclose(xyz[ok], ref[:, :3, 3], atol=1e-9)
    assert np.allclose(Rotation.from_quat(q[ok]).as_matrix(), ref[:, :3, :3], atol=1e-9)


def test_lookup_between_siblings_and_inverse() -> None:
    """T_a_b from a common ancestor: inv(T_root_a) T_root_b; and T_b_a is its inverse."""
    rng = np.random.default_rng(1)
    t = np.arange(0, 10, dtype=np.int64) * 10**8
    ea, eb = _edge("root", "a", t, rng), _edge("root", "b", t, rng, static=True)
    buf = TfBuffer({"a": ea, "b": eb})
    tq = np.array([1 * 10**8, 25 * 10**7], np.int64)
    xyz, q, ok = buf.lookup("a", "b", tq)
    ra, rb = _reference(ea, tq), _reference(eb, tq)
    ref = np.linalg.inv(ra) @ rb
    assert ok.all()
    assert np.allclose(xyz, ref[:, :3, 3]) and np.allclose(Rotation.from_quat(q).as_matrix(), ref[:, :3, :3])
    xyz2, q2, _ = buf.lookup("b", "a", tq)
    back = quat_multiply(q, q2)
    assert np.allclose(np.abs(back[:, 3]), 1.0)


def test_slerp_takes_the_shorter_arc() -> None:
    q0 = np.array([[0.0, 0.0, np.sin(0.1), np.cos(0.1)]])
    q1 = -np.array([[0.0, 0.0, np.sin(0.2), np.cos(0.2)]])       # the same rotation, other sign
    mid = slerp(q0, q1, np.array([0.5]))
    assert np.isclose(abs(2 * np.arctan2(mid[0, 2], mid[0, 3])) % (2 * np.pi), 0.3)


def test_chain_errors_name_frames_and_parents() -> None:
    rng = np.random.default_rng(2)
    t = np.array([0, 10], np.int64)
    buf = TfBuffer({"base_link": _edge("odom", "base_link", t, rng),
                    "cam": _edge("world", "cam", t, rng)})
    with pytest.raises(BagError, match=r"no frame 'map'.*base_link \(parent odom\)"):
        buf.lookup("map", "base_link", t)
    with pytest.raises(BagError, match=r"do not connect.*cam \(parent world\)"):
        buf.lookup("odom", "cam", t)
    xyz, _, ok = buf.lookup("/odom", "/base_link", t)        # ROS 1's leading '/' ignored
    assert ok.all() and np.allclose(xyz, buf.edges["base_link"].xyz)
