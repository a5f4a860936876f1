"""VLP / SLAM readers, association by time and grouping into key points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mapcal.errors import AssociationError, InputError, MapcalError
from mapcal.keypoints import (
    associate,
    group_keypoints,
    layout_keypoints,
    read_slam_poses,
    read_vlp_csv,
    yaw_from_quaternion,
)

SLAM_T = np.array([10.0, 10.1, 10.2, 10.3])
SLAM_POSE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.5], [2.0, 1.0, 1.0], [3.0, 1.0, 1.5]])


# --------------------------------------------------------------------------- association


class TestAssociate:
    def test_interpolates_linearly_in_xy(self):
        a = associate(np.array([10.05, 10.25]), SLAM_T, SLAM_POSE)
        assert a.paired.tolist() == [True, True]
        assert np.allclose(a.pose, [[0.5, 0.0, 0.25], [2.5, 1.0, 1.25]])

    def test_yaw_takes_the_shorter_arc(self):
        pose = np.array([[0, 0, math.radians(170)], [0, 0, math.radians(-170)]])
        a = associate(np.array([0.05]), np.array([0.0, 0.1]), pose)
        assert math.isclose(abs(a.pose[0, 2]), math.pi, abs_tol=1e-9)

    @pytest.mark.parametrize("offset", [2.5, -2.5])
    def test_offset_is_vlp_clock_minus_slam_clock(self, offset):
        vlp_t = np.array([10.1, 10.2]) + offset      # VLP clock runs `offset` s ahead
        a = associate(vlp_t, SLAM_T, SLAM_POSE, time_offset=offset)
        assert a.paired.all()
        assert np.allclose(a.pose[:, :2], SLAM_POSE[1:3, :2])
        with pytest.raises(AssociationError):
            associate(vlp_t, SLAM_T, SLAM_POSE, time_offset=-offset)

    def test_max_dt_edge_is_inclusive_on_both_sides(self):
        t = np.array([0.0, 0.2, 0.4])
        pose = np.zeros((3, 3))
        a = associate(np.array([0.1, 0.3]), t, pose, max_dt=0.1)
        assert a.paired.all()
        with pytest.raises(AssociationError, match="raise --max-dt"):
            associate(np.array([0.1, 0.3]), t, pose, max_dt=0.0999)
        c = associate(np.array([0.1, 0.0, 0.4, 0.45]), t, pose, max_dt=0.09)
        assert c.paired.tolist() == [False, True, True, False]   # exact hits pair, ends don't

    @pytest.mark.parametrize("epoch", [0.0, 1.7e9])
    def test_max_dt_holds_at_unix_epoch_times(self, epoch):
        """Stamps near 1.7e9 s (ROS bags) must not widen the tolerance to seconds."""
        t = epoch + np.array([0.0, 0.2, 0.4])
        pose = np.column_stack([np.arange(3.0), np.zeros(3), np.zeros(3)])
        a = associate(epoch + np.array([0.1, 0.3]), t, pose, max_dt=0.1)
        assert a.paired.all()
        np.testing.assert_allclose(a.pose[:, 0], [0.5, 1.5], atol=1e-5)
        with pytest.raises(AssociationError, match="raise --max-dt"):
            associate(epoch + np.array([0.1, 0.3]), t, pose, max_dt=0.0999)
        sparse = epoch + np.array([0.0, 1.0, 2.0])
        b = associate(epoch + np.array([0.5, 1.4, 2.0]), sparse, pose, max_dt=0.1, )
        assert b.paired.tolist() == [False, False, True]

    def test_observations_outside_the_stream_are_unpaired(self):
        a = associate(np.array([9.0, 10.15, 10.31, 11.0]), SLAM_T, SLAM_POSE)
        assert a.paired.tolist() == [False, True, False, False]
        assert a.n_unpaired == 3

    def test_no_match_names_both_time_ranges(self):
        with pytest.raises(AssociationError, match=r"VLP times 100\.000\.\.\.101\.000 s.*SLAM times "
                                                   r"10\.000\.\.\.10\.300 s.*--time-offset"):
            associate(np.array([100.0, 101.0]), SLAM_T, SLAM_POSE)

    def test_unsorted_vlp_times_pair_each_with_its_own_pose(self):
        a = associate(np.array([10.25, 10.05]), SLAM_T, SLAM_POSE)
        assert np.allclose(a.pose[:, 0], [2.5, 0.5])

    def test_bad_arguments(self):
        with pytest.raises(InputError, match="max-dt"):
            associate(np.array([10.0]), SLAM_T, SLAM_POSE, max_dt=-1)
        with pytest.raises(InputError, match="strictly increasing"):
            associate(np.array([10.0]), SLAM_T[::-1], SLAM_POSE)


# --------------------------------------------------------------------------- readers


def test_tum_reader_sorts_drops_duplicates_and_reads_yaw(tmp_path):
    yaw = 2.0
    qz, qw = math.sin(yaw / 2), math.cos(yaw / 2)
    p = tmp_path / "s.tum"
    p.write_text(f"# comment\n2.0 1 2 0 0 0 {qz} {qw}\n1.0 0 0 0 0 0 0 1\n1.0 9 9 0 0 0 0 1\n")
    traj = read_slam_poses(p)
    assert traj.t.tolist() == [1.0, 2.0]
    assert np.allclose(traj.pose, [[0, 0, 0], [1, 2, yaw]])
    assert traj.n_reordered == 3 - 1 and traj.n_duplicates == 1


def test_csv_slam_reader_and_quaternion_yaw(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("t,x,y,yaw\n0.0,1,2,0.5\n0.1,1.5,2,0.6\n")
    traj = read_slam_poses(p)
    assert np.allclose(traj.pose[1], [1.5, 2.0, 0.6])
    angles = np.linspace(-3, 3, 7)
    assert np.allclose(yaw_from_quaternion(0 * angles, 0 * angles, np.sin(angles / 2),
                                           np.cos(angles / 2)), angles)


def test_vlp_reader_normalises_ids_and_counts_duplicates(tmp_path):
    p = tmp_path / "v.csv"
    p.write_text("t,landmark_id,x,y,z\n0.2,01,1,2,0\n0.1,A,3,4,0\n0.1,A,3,4,0\n")
    vlp = read_vlp_csv(p)
    assert vlp.landmark_id.tolist() == ["A", "1"]
    assert vlp.t.tolist() == [0.1, 0.2]
    assert vlp.n_duplicates == 1 and vlp.n_reordered > 0


@pytest.mark.parametrize(("text", "match"), [
    ("", "empty"),
    ("t,landmark_id,x\n0,1,2\n", "lacks column"),
    ("t,landmark_id,x,y\n", "no data rows"),
    ("t,landmark_id,x,y\n0,1,nan,2\n", "line 2, column 'x'"),
    ("t,landmark_id,x,y\n0,1,inf,2\n", "finite"),
    ("t,landmark_id,x,y\n0,1,2\n", "fields"),
    ("t,landmark_id,x,y\n0,,2,3\n", "empty"),
    ("t,landmark_id,x,y,z\n0,1,2,3,nan\n", "column 'z'"),
    ("t,landmark_id,x,y,yaw\n0,1,2,3,east\n", "column 'yaw'"),
])
def test_vlp_reader_errors(tmp_path, text, match):
    p = tmp_path / "v.csv"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        read_vlp_csv(p)


@pytest.mark.parametrize(("text", "match"), [
    ("# only a comment\n", "empty"),
    ("0 1 2 3 0 0 0\n", "exactly 8"),
    ("0 1 2 3 0 0 0 x\n", "column 'qw'"),
    ("0 1 2 3 0 0 0 0\n", "zero length"),
    ("t,x,y\n0,1,2\n", "lacks column"),
])
def test_slam_reader_errors(tmp_path, text, match):
    p = tmp_path / "s.tum"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        read_slam_poses(p)


def test_missing_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_vlp_csv(tmp_path / "nope.csv")
    with pytest.raises(InputError, match="not found"):
        read_slam_poses(tmp_path / "nope.tum")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.one_of(st.binary(max_size=300), st.text(
    alphabet=st.sampled_from(list("0123456789.,-e \n#tnaxylandmark_idTqwzinf")), max_size=300)))
def test_readers_raise_only_mapcal_errors(tmp_path, data):
    p = tmp_path / "fuzz.txt"
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    for reader in (read_vlp_csv, read_slam_poses):
        try:
            out = reader(p)
        except MapcalError:
            continue
        assert len(out) >= 1 and np.isfinite(out.t).all()


# --------------------------------------------------------------------------- grouping


def test_group_keypoints_median_count_spread():
    ids = np.array(["2", "1", "1", "1", "2", "10"])
    vlp = np.array([[5, 5], [0, 0], [0.1, 0], [9.0, 9.0], [5, 5.2], [7, 7]])
    slam = vlp + [100.0, 0.0]
    paired = np.array([True, True, True, True, True, False])
    kps = group_keypoints(ids, vlp, slam, paired)
    assert [k.landmark for k in kps] == ["1", "2"]                  # "10" had no pair
    assert kps[0].n == 3 and kps[0].vlp_xy == (0.1, 0.0)             # median resists the 9,9 outlier
    assert kps[0].slam_xy == (100.1, 0.0)
    assert math.isclose(kps[1].spread_m, 0.1)


def test_layout_keypoint_is_mark_plus_offset_at_local_scale():
    world_to_layout = np.array([[20.0, 0.0], [0.0, -25.0]])       # 0.05 m/px in u, 0.04 in v, v down
    out = layout_keypoints(np.array([[100.0, 200.0]]), np.array([[0.1, 0.2]]), world_to_layout)
    assert np.allclose(out, [[102.0, 195.0]])


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), offset=st.floats(-50, 50))
def test_association_matches_numpy_interp(seed, offset):
    rng = np.random.default_rng(seed)
    slam_t = np.cumsum(rng.uniform(0.01, 0.2, 50))
    pose = np.column_stack([rng.normal(size=50), rng.normal(size=50), rng.uniform(-np.pi, np.pi, 50)])
    vlp_t = rng.uniform(slam_t[0], slam_t[-1], 30) + offset
    a = associate(vlp_t, slam_t, pose, max_dt=1.0, time_offset=offset)
    assert a.paired.all()
    assert np.allclose(a.pose[:, 0], np.interp(vlp_t - offset, slam_t, pose[:, 0]), atol=1e-6)
    assert np.allclose(a.pose[:, 1], np.interp(vlp_t - offset, slam_t, pose[:, 1]), atol=1e-6)
    lo = np.searchsorted(slam_t, vlp_t - offset) - 1
    gaps = np.maximum(vlp_t - offset - slam_t[lo], slam_t[lo + 1] - (vlp_t - offset))
    if (gaps <= 0.05 + 1e-9).any():
        tight = associate(vlp_t, slam_t, pose, max_dt=0.05, time_offset=offset)
        assert np.array_equal(tight.paired, gaps <= 0.05 + 1e-9)
    else:
        with pytest.raises(AssociationError):
            associate(vlp_t, slam_t, pose, max_dt=0.05, time_offset=offset)
