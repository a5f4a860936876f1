"""YAML numbers: YAML 1.2 floats read wherever a number is expected, plain decimals written."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.gridmap import OccupancyMap, load_map, map_yaml_text, save_map
from mapcal.yamlio import YamlLoader, dump_yaml, parse_yaml, plain_float


@pytest.mark.parametrize("text,value", [
    ("5e-2", 0.05), ("1e-05", 1e-05), (".5", 0.5), ("+1.0e+3", 1000.0), ("1E5", 1e5),
    ("-2.5e-3", -0.0025), (".5e3", 500.0), ("0.196", 0.196), ("-.25", -0.25), ("1_000.5", 1000.5),
])
def test_yaml12_floats_are_floats(text, value):
    assert parse_yaml(f"v: {text}") == {"v": value}
    assert isinstance(parse_yaml(f"v: {text}")["v"], float)


@pytest.mark.parametrize("text,value", [("'5e-2'", "5e-2"), ("12e", "12e"), ("e5", "e5"),
                                        ("3", 3), ("1e", "1e"), ("0x1F", 31), ("1.2.3", "1.2.3")])
def test_other_scalars_keep_their_type(text, value):
    assert parse_yaml(f"v: {text}") == {"v": value}


def test_the_resolver_is_ours_only():
    assert yaml.safe_load("v: 5e-2") == {"v": "5e-2"}  # PyYAML's own SafeLoader is untouched
    assert issubclass(YamlLoader, yaml.SafeLoader)


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_plain_float_round_trips_in_every_reader(value):
    text = plain_float(value)
    assert "e" not in text.lower() and "." in text
    assert yaml.safe_load(f"v: {text}")["v"] == value            # PyYAML's YAML 1.1 resolver
    assert parse_yaml(f"v: {text}")["v"] == value
    assert float(text) == value                                   # yaml-cpp / strtod


def test_dump_yaml_writes_no_exponents():
    text = dump_yaml({"a": [1e-05, 4.3924e-05, 1e22, -0.0]}, default_flow_style=None)
    assert re.search(r"\de", text, re.IGNORECASE) is None
    assert yaml.safe_load(text) == {"a": [1e-05, 4.3924e-05, 1e22, 0.0]}


def test_map_yaml_origin_has_no_float_noise(tmp_path):
    grid = np.zeros((4, 4), np.int8)
    noisy = (-18.85, -0.5500000000000007, 1e-05)
    text = map_yaml_text("m.pgm", 0.05, noisy)
    assert "origin: [-18.85, -0.55, 0.00001]" in text
    path = save_map(OccupancyMap.from_occupancy_grid(grid, 0.05, noisy), tmp_path / "m.yaml")
    m = load_map(path)
    assert m.origin == pytest.approx((-18.85, -0.55, 1e-05), abs=1e-12)
    assert yaml.safe_load(path.read_text())["origin"][2] == 1e-05  # a number for PyYAML too


def test_map_yaml_with_yaml12_numbers_loads(tmp_path):
    cv2 = pytest.importorskip("cv2")
    cv2.imwrite(str(tmp_path / "m.pgm"), np.full((3, 3), 254, np.uint8))
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 5e-2\norigin: [-1e1, .5, 0]\n"
                                     "negate: 0\noccupied_thresh: 6.5e-1\nfree_thresh: 1.96e-1\n")
    m = load_map(tmp_path / "m.yaml")
    assert m.resolution == 0.05 and m.origin == (-10.0, 0.5, 0.0)
    assert m.occupied_thresh == 0.65 and math.isclose(m.free_thresh, 0.196)


@pytest.mark.parametrize("text", ["0E0", "1e5", "5e-2", ".5e3", "+1.0e+3", "12e", "0.5"])
def test_strings_that_look_like_yaml12_floats_are_quoted(text):
    written = dump_yaml({"alias": text})
    assert parse_yaml(written) == {"alias": text}
    assert yaml.safe_load(written) == {"alias": text}


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.text(max_size=8))
def test_any_string_round_trips_through_our_dumper_and_loader(text):
    assert parse_yaml(dump_yaml({"s": text})) == {"s": text}
