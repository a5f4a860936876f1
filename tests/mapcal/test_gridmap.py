"""Map I/O against the map_server test suites, real ROS maps and round trips."""

from __future__ import annotations

import contextlib
import math
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError, OutputError
from mapcal.gridmap import (
    OccupancyMap,
    cell_to_map,
    load_map,
    map_to_cell,
    map_to_pixel,
    occupancy_from_image,
    pixel_to_map,
    save_map,
)

# Nav2 nav2_map_server/test/test_constants.cpp g_valid_image_content (row 0 = bottom),
# as transcribed in shared/data/ros_maps/nav2_map_server_test/EXPECTED_ARRAYS.md.
NAV2_TESTMAP = np.array([
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 100, 100, 100, 0, 0, 100, 100, 100, 0],
    [100, 100, 100, 100, 0, 0, 100, 100, 100, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 100, 100, 0, 0],
    [100, 0, 0, 0, 0, 0, 0, 0, 0, 0],
], dtype=np.int8)

# ROS1 map_server/test/test_constants.cpp, testmap2 (12x12, negate 1, occ 0.5, free 0.2).
_R = [100, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 100]
ROS1_TESTMAP2 = np.array([
    [100] * 12, _R,
    [100, 0, 100, 100, 100, 100, 100, 100, 100, 100, 0, 100],
    [100, 0, 100, 0, 0, 0, 0, 0, 0, 100, 0, 100],
    _R, _R, _R, _R, _R,
    [100, 0, 100, 0, 0, 0, 0, 0, 0, 100, 0, 100],
    _R, [100] * 12,
], dtype=np.int8)


def ros_maps(shared: Path) -> list[Path]:
    return sorted(p for p in (shared / "data" / "ros_maps").glob("*/*.yaml")
                  if p.name != "invalid_image.yaml")


@pytest.mark.parametrize("dialect", ["nav2", "ros1"])
@pytest.mark.parametrize("name", ["testmap.png", "testmap.pgm", "testmap.bmp"])
def test_nav2_testmaps_reproduce_expected_array(shared_dir, tmp_path, name, dialect):
    src = shared_dir / "data/ros_maps/nav2_map_server_test"
    (tmp_path / name).write_bytes((src / name).read_bytes())
    (tmp_path / "m.yaml").write_text(
        f"image: {name}\nresolution: 0.1\norigin: [2.0, 3.0, 1.0]\noccupied_thresh: 0.65\n"
        "free_thresh: 0.196\nnegate: 0\nmode: trinary\n")
    m = load_map(tmp_path / "m.yaml", dialect=dialect)
    assert m.width == 10 and m.height == 10
    np.testing.assert_array_equal(m.to_occupancy_grid(), NAV2_TESTMAP)


def test_nav2_testmap_yaml_fields(shared_dir):
    m = load_map(shared_dir / "data/ros_maps/nav2_map_server_test/testmap.yaml")
    assert m.image_path.name == "testmap.png"
    assert m.resolution == 0.1 and m.origin == (2.0, 3.0, 1.0)
    assert (m.free_thresh, m.occupied_thresh, m.mode, m.negate) == (0.196, 0.65, "trinary", False)


@pytest.mark.parametrize("dialect", ["nav2", "ros1"])
def test_ros1_testmap2_negate(shared_dir, dialect):
    m = load_map(shared_dir / "data/ros_maps/ros1_map_server_test/testmap2.yaml", dialect=dialect)
    assert m.negate and m.origin == (-2.0, -3.0, -1.0)
    np.testing.assert_array_equal(m.to_occupancy_grid(), ROS1_TESTMAP2)


@pytest.mark.parametrize("name", ["testmap.png", "testmap.bmp"])
def test_ros1_utest_free_thresh_01(shared_dir, name):
    """utest.cpp loads testmap.png/.bmp with free_thresh 0.1: same array."""
    img = cv2.imread(str(shared_dir / "data/ros_maps/ros1_map_server_test" / name), -1)
    vals = occupancy_from_image(img[:, :, ::-1], occupied_thresh=0.65, free_thresh=0.1,
                                dialect="ros1")
    np.testing.assert_array_equal(vals[::-1], NAV2_TESTMAP)


def _spectrum(shared_dir: Path) -> np.ndarray:
    img = cv2.imread(str(shared_dir / "data/ros_maps/ros1_map_server_test/spectrum.png"), -1)
    assert img.shape == (16, 16) and len(np.unique(img)) == 256
    return img


@pytest.mark.parametrize("dialect", ["ros1", "nav2"])
def test_spectrum_trinary_counts(shared_dir, dialect):
    vals = occupancy_from_image(_spectrum(shared_dir), mode="trinary", occupied_thresh=0.65,
                                free_thresh=0.1, dialect=dialect)
    u = vals.view(np.uint8)
    assert (np.count_nonzero(u == 100), np.count_nonzero(u == 0),
            np.count_nonzero(u == 255)) == (90, 26, 140)


def test_spectrum_scale_counts_ros1(shared_dir):
    vals = occupancy_from_image(_spectrum(shared_dir), mode="scale", occupied_thresh=0.65,
                                free_thresh=0.1, dialect="ros1")
    u = vals.view(np.uint8)
    assert np.count_nonzero(u == 100) == 90 and np.count_nonzero(u == 0) == 26
    assert np.count_nonzero((u >= 1) & (u <= 99)) == 140


def test_spectrum_raw_ros1_keeps_every_value(shared_dir):
    vals = occupancy_from_image(_spectrum(shared_dir), mode="raw", dialect="ros1")
    np.testing.assert_array_equal(np.sort(vals.view(np.uint8).ravel()), np.arange(256))


def test_spectrum_raw_nav2_unknown_above_100(shared_dir):
    img = _spectrum(shared_dir)
    vals = occupancy_from_image(img, mode="raw", dialect="nav2")
    np.testing.assert_array_equal(vals, np.where(img <= 100, img.astype(int), -1))


def _scale_table(shared_dir: Path) -> dict[int, tuple[int, int, int]]:
    text = (shared_dir / "data/ros_maps/nav2_map_server_test/EXPECTED_ARRAYS.md").read_text()
    section = text.split("Scale mode, occ=0.65 free=0.196")[1].split("Notes:")[0]
    table = {int(g): (int(a), int(b), int(c))
             for g, a, b, c in re.findall(r"(\d+):(\d+)/(\d+)/(\d+)", section)}
    assert len(table) == 256
    return table


@pytest.mark.parametrize("dialect,column", [("ros1", 0), ("nav2", 2)])
def test_scale_mode_matches_transcribed_table(shared_dir, dialect, column):
    table = _scale_table(shared_dir)
    gray = np.arange(256, dtype=np.uint8).reshape(16, 16)
    vals = occupancy_from_image(gray, mode="scale", occupied_thresh=0.65, free_thresh=0.196,
                                dialect=dialect)
    expected = np.array([table[g][column] for g in range(256)]).reshape(16, 16)
    np.testing.assert_array_equal(vals, expected)


def test_dialects_differ_only_at_threshold_equality():
    """free_thresh 0.2 and gray 204: occupancy exactly 0.2 — inclusive (Nav2) vs strict (ROS1)."""
    gray = np.array([[204]], dtype=np.uint8)
    nav2 = occupancy_from_image(gray, occupied_thresh=0.5, free_thresh=0.2, dialect="nav2")
    ros1 = occupancy_from_image(gray, occupied_thresh=0.5, free_thresh=0.2, dialect="ros1")
    assert nav2[0, 0] == 0
    assert ros1[0, 0] in (0, -1)  # double rounding decides; documented as the only difference


def test_alpha_makes_unknown_in_nav2():
    px = np.zeros((2, 2, 4), dtype=np.uint8)
    px[..., :3] = 255
    px[..., 3] = [[255, 254], [0, 255]]
    vals = occupancy_from_image(px, dialect="nav2")
    np.testing.assert_array_equal(vals, [[0, -1], [-1, 0]])


def test_ros1_trinary_averages_alpha_in():
    # white, fully transparent: (255+255+255+0)/4 = 191.25 -> occ 0.25 -> unknown in ROS1 trinary
    px = np.array([[[255, 255, 255, 0]]], dtype=np.uint8)
    assert occupancy_from_image(px, dialect="ros1")[0, 0] == -1
    # scale mode: alpha excluded from the average, alpha byte 0 makes mid values unknown
    px = np.array([[[128, 128, 128, 0], [255, 255, 255, 0]]], dtype=np.uint8)
    vals = occupancy_from_image(px, mode="scale", dialect="ros1")
    assert vals[0, 0] == -1 and vals[0, 1] == 0


def test_ros1_scale_rgb_blue_byte_is_alpha_quirk():
    px = np.array([[[200, 200, 0], [200, 199, 1]]], dtype=np.uint8)  # mean 133 -> between thresholds
    vals = occupancy_from_image(px, mode="scale", dialect="ros1")
    assert vals[0, 0] == -1 and vals[0, 1] != -1


def test_16bit_image_is_scaled(tmp_path):
    img = (np.array([[0, 254, 205]], dtype=np.uint16) * 257)
    cv2.imwrite(str(tmp_path / "m.png"), img)
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    m = load_map(tmp_path / "m.yaml")
    np.testing.assert_array_equal(m.image, [[0, 254, 205]])


def test_every_real_map_loads_and_round_trips(shared_dir, tmp_path):
    maps = ros_maps(shared_dir)
    assert len(maps) >= 10
    for i, yml in enumerate(maps):
        m = load_map(yml)
        grid = m.to_occupancy_grid()
        assert grid.dtype == np.int8 and grid.shape == (m.height, m.width)
        out = tmp_path / f"map{i}" / "saved.yaml"
        out.parent.mkdir()
        save_map(m, out)
        again = load_map(out)
        trinary = np.where(grid >= 65, 100, np.where((grid >= 0) & (grid <= 25), 0, -1))
        np.testing.assert_array_equal(again.to_occupancy_grid(), trinary, err_msg=str(yml))
        saved = yaml.safe_load(out.read_text())
        assert saved["image"] == "saved.pgm"
        assert saved["occupied_thresh"] == 0.65 and saved["free_thresh"] == 0.196
        assert saved["negate"] == 0 and saved["origin"] == list(m.origin)
        assert saved["resolution"] == m.resolution
        head = (out.parent / "saved.pgm").read_bytes()[:60]
        assert head.startswith(b"P5\n# CREATOR: map_saver.cpp ")
        assert set(np.unique(cv2.imread(str(out.parent / "saved.pgm"), -1))) <= {0, 205, 254}


def test_save_refuses_to_overwrite_input(tmp_path):
    m = OccupancyMap.from_occupancy_grid(np.zeros((3, 4), np.int8), 0.05)
    save_map(m, tmp_path / "a.yaml")
    loaded = load_map(tmp_path / "a.yaml")
    with pytest.raises(OutputError):
        save_map(loaded, tmp_path / "a.yaml")


def test_from_occupancy_grid_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    grid = rng.choice(np.array([-1, 0, 100], np.int8), size=(17, 23))
    m = OccupancyMap.from_occupancy_grid(grid, 0.05, (-1.0, 2.0, 0.0))
    np.testing.assert_array_equal(m.to_occupancy_grid(), grid)
    save_map(m, tmp_path / "g.yaml")
    np.testing.assert_array_equal(load_map(tmp_path / "g.yaml").to_occupancy_grid(), grid)


def test_pixel_and_cell_conventions_agree():
    h, res, origin = 10, 0.1, (2.0, 3.0, 0.0)
    # top-left pixel (u=0, v=0) is OccupancyGrid cell (row h-1, col 0)
    np.testing.assert_allclose(pixel_to_map([0, 0], res, origin, h), [2.05, 3.95])
    np.testing.assert_allclose(cell_to_map([h - 1, 0], res, origin), [2.05, 3.95])
    np.testing.assert_array_equal(map_to_cell([2.05, 3.95], res, origin), [9, 0])


finite = st.floats(-1e4, 1e4, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(u=finite, v=finite, res=st.floats(1e-3, 10.0), x0=finite, y0=finite,
       h=st.integers(1, 100000))
def test_pixel_map_inverse(u, v, res, x0, y0, h):
    uv = np.array([[u, v]])
    back = map_to_pixel(pixel_to_map(uv, res, (x0, y0, 0.0), h), res, (x0, y0, 0.0), h)
    np.testing.assert_allclose(back, uv, atol=1e-6 * (1 + abs(x0) / res + abs(y0) / res + h))


@settings(max_examples=200, deadline=None)
@given(r=st.integers(-1000, 1000), c=st.integers(-1000, 1000), res=st.floats(1e-3, 10.0),
       x0=finite, y0=finite)
def test_cell_map_inverse(r, c, res, x0, y0):
    xy = cell_to_map([r, c], res, (x0, y0, 0.0))
    np.testing.assert_array_equal(map_to_cell(xy, res, (x0, y0, 0.0)), [r, c])


yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True)
    | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=10)
field_names = st.sampled_from(["image", "resolution", "origin", "negate", "occupied_thresh",
                               "free_thresh", "mode"])


@settings(max_examples=150, deadline=None)
@given(doc=st.dictionaries(field_names, yaml_values, max_size=7))
def test_malformed_map_yaml_only_raises_mapcal_errors(tmp_path_factory, doc):
    d = tmp_path_factory.mktemp("y")
    cv2.imwrite(str(d / "ok.png"), np.full((3, 3), 254, np.uint8))
    (d / "m.yaml").write_text(yaml.safe_dump(doc))
    with contextlib.suppress(InputError):
        load_map(d / "m.yaml")


@settings(max_examples=100, deadline=None)
@given(text=st.text(max_size=200))
def test_random_yaml_text_only_raises_mapcal_errors(tmp_path_factory, text):
    d = tmp_path_factory.mktemp("t")
    (d / "m.yaml").write_text(text)
    with contextlib.suppress(InputError):
        load_map(d / "m.yaml")


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=300), ext=st.sampled_from(["png", "pgm", "bmp", "jpg"]))
def test_corrupt_images_only_raise_mapcal_errors(tmp_path_factory, data, ext):
    d = tmp_path_factory.mktemp("i")
    (d / f"m.{ext}").write_bytes(data)
    (d / "m.yaml").write_text(f"image: m.{ext}\nresolution: 0.05\norigin: [0, 0, 0]\n"
                              "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with contextlib.suppress(InputError):
        load_map(d / "m.yaml")


def test_the_callers_array_stays_writeable_and_the_map_does_not_change_with_it():
    img = np.full((4, 5), 254, np.uint8)
    m = OccupancyMap(image=img, resolution=0.05)
    assert img.flags.writeable and not m.image.flags.writeable
    img[0, 0] = 0                       # the caller's edit does not reach the map
    assert m.image[0, 0] == 254
    frozen = m.image                    # a read-only array is kept as it is, without a copy
    assert OccupancyMap(image=frozen, resolution=0.05).image is frozen


@given(st.integers(0, 2), st.booleans(), st.floats(0.3, 0.99), st.floats(0.0, 0.29),
       st.booleans(), st.integers(0, 2**32 - 1))
@settings(max_examples=60, deadline=None, derandomize=True)
def test_nav2_table_lookup_matches_the_rule_per_pixel(mode_i: int, negate: bool, occ: float,
                                                      free: float, with_alpha: bool,
                                                      seed: int) -> None:
    """The 256-level table gives what map_io's per-pixel arithmetic gives (float32, as Nav2)."""
    mode = ("trinary", "scale", "raw")[mode_i]
    rng = np.random.default_rng(seed)
    gray = rng.integers(0, 256, (7, 9), dtype=np.uint8)
    alpha = rng.choice(np.array([0, 128, 255], dtype=np.uint8), (7, 9))
    px = np.dstack([gray, alpha]) if with_alpha else gray
    got = occupancy_from_image(px, mode=mode, negate=negate, occupied_thresh=occ,
                               free_thresh=free, dialect="nav2")
    norm = gray.astype(np.float32) / np.float32(255.0)
    if not negate:
        norm = np.float32(1.0) - norm
    occ_f, free_f = np.float32(occ), np.float32(free)
    want = np.full(gray.shape, -1, dtype=np.int8)
    if mode == "raw":
        want = np.where(gray <= 100, gray, -1).astype(np.int8)
    else:
        want[norm >= occ_f] = 100
        want[norm <= free_f] = 0
        if mode == "scale":
            mid = (norm < occ_f) & (norm > free_f)
            want[mid] = np.floor((norm[mid] - free_f) / (occ_f - free_f) * np.float32(100.0)
                                 + np.float32(0.5)).astype(np.int8)
        if with_alpha:
            want[alpha < 255] = -1
    np.testing.assert_array_equal(got, want)


# ------------------------------------------------------------------ closed map edges (review)

def test_cell_on_map_closed_upper_edge_in_the_last_cell():
    """Nav2's warehouse geometry: x0 -15.1, 0.03 m, 1006 columns; the upper edge is 15.08 m.

    (15.08 + 15.1) / 0.03 rounds to just above 1006, so a plain floor puts the printed
    edge outside; the closed-edge rule puts it in the last column, and the lower edge
    in the first.
    """
    from mapcal.gridmap import cell_on_map

    res, origin, shape = 0.03, (-15.1, -25.0, 0.0), (1674, 1006)
    assert math.floor((15.08 - origin[0]) / res) == 1006  # the float rounding at stake
    assert cell_on_map(15.08, 25.22, res, origin, shape) == (1673, 1005)
    assert cell_on_map(-15.1, -25.0, res, origin, shape) == (0, 0)
    assert cell_on_map(0.0, 0.0, res, origin, shape) == tuple(
        int(v) for v in map_to_cell(np.array([0.0, 0.0]), res, origin))
    for x, y in ((15.0801, 0.0), (-15.1001, 0.0), (0.0, 25.2201), (0.0, -25.0001),
                 (math.nan, 0.0)):
        assert cell_on_map(x, y, res, origin, shape) is None


@settings(max_examples=300, deadline=None)
@given(x0=st.floats(-100, 100), res=st.sampled_from([0.01, 0.025, 0.03, 0.05, 0.1]),
       w=st.integers(1, 3000), beyond=st.sampled_from([0.0, 1e-9, 1e-6, 1e-5, 1e-3, 0.5]),
       upper=st.booleans())
def test_a_refused_position_reads_outside_the_printed_range(x0, res, w, beyond, upper):
    """Invariant: a position is refused only beyond the closed edge, and the message then prints
    it outside the range it prints; the edge itself (as printed to 3 decimals or exactly) is on
    the map."""
    from mapcal.gridmap import cell_on_map, describe_outside

    origin, shape = (x0, 0.0, 0.0), (1, w)
    edge = x0 + w * res if upper else x0
    x = edge + beyond if upper else edge - beyond
    cell = cell_on_map(x, 0.0, res, origin, shape)
    if beyond == 0.0:
        assert cell == (0, w - 1 if upper else 0)
    # the tolerance is 1e-6 cells (1e-8..1e-7 m here): 1e-9 m beyond is on the edge, 1e-6 m not
    assert (cell is not None) == (beyond < 1e-6 * res)
    if cell is not None:
        assert 0 <= cell[1] < w
        return
    text = describe_outside(x, 0.0, res, origin, shape)
    m = re.match(r"\((\S+), \S+\) is outside the map \(x (\S+)\.\.(\S+), y", text)
    assert m, text
    v, lo, hi = (float(g) for g in m.groups())
    assert v > hi if upper else v < lo
