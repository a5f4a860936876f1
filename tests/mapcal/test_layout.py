"""layout.yaml reader: fields, id normalisation, errors (only MapcalError escapes)."""

from __future__ import annotations

import contextlib

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError, MapcalError
from mapcal.layout import load_layout, normalise_id

GOOD = """image: floor.png
nominal_resolution: 0.05
landmarks:
  - {id: 1, pixel: [412.0, 218.5], world: [3.20, 7.85, 2.70]}
  - {id: "B2", pixel: [10, 20], world: [1, 2]}
  - {id: 3, pixel: [30, 40]}
labels:
  - {id: D49, name: "Johnny's cubicle", pixel: [530, 610], yaw_deg: 90, aliases: [johnny]}
  - {id: 7, pixel: [1, 2]}
"""


@pytest.fixture()
def layout_dir(tmp_path):
    img = np.full((700, 600, 4), 255, np.uint8)
    img[:10, :, :3] = 0
    img[20:30, :, 3] = 0          # transparent: composited over white
    img[20:30, :, :3] = 0
    cv2.imwrite(str(tmp_path / "floor.png"), img)
    return tmp_path


def test_reads_every_field(layout_dir):
    (layout_dir / "layout.yaml").write_text(GOOD)
    lay = load_layout(layout_dir / "layout.yaml")
    assert lay.image.shape == (700, 600) and lay.image[0, 0] == 0 and lay.image[25, 0] == 255
    assert lay.nominal_resolution == 0.05 and lay.occupied_thresh == 0.65
    assert [lm.id for lm in lay.landmarks] == ["1", "B2", "3"]
    assert lay.landmarks[0].world == (3.2, 7.85, 2.7)
    assert lay.landmarks[1].world == (1.0, 2.0, 0.0) and lay.landmarks[2].world is None
    d49 = lay.labels[0]
    assert (d49.id, d49.name, d49.pixel, d49.yaw_deg, d49.aliases) == \
        ("D49", "Johnny's cubicle", (530.0, 610.0), 90.0, ("johnny",))
    assert lay.labels[1].name == "7"
    assert lay.landmark("1") is lay.landmark(1) is lay.landmarks[0]


@pytest.mark.parametrize(("value", "expected"), [(1, "1"), ("1", "1"), (" 01 ", "1"), (2.0, "2"),
                                                 ("A7", "A7"), ("1.5", "1.5")])
def test_ids_normalise(value, expected):
    assert normalise_id(value) == expected


@pytest.mark.parametrize(("edit", "match"), [
    (("image: floor.png", "image: missing.png"), "not found|missing"),
    (("nominal_resolution: 0.05", "nominal_resolution: -1"), "nominal_resolution"),
    (("{id: 3, pixel: [30, 40]}", "{id: 1, pixel: [30, 40]}"), "is the same id as"),
    (("{id: 3, pixel: [30, 40]}", "{id: \"\\u200b\", pixel: [30, 40]}"), "empty once spaces"),
    (("pixel: [30, 40]", "pixel: [30]"), "pixel"),
    (("pixel: [30, 40]", "pixel: [.nan, 40]"), "finite"),
    (("world: [1, 2]", "world: [1, 2, 3, 4]"), "world"),
    (("yaw_deg: 90", "yaw_deg: east"), "yaw_deg"),
    (("labels:", "colour: red\nlabels:"), "unknown key"),
    (("{id: 3, pixel: [30, 40]}", "{id: true, pixel: [30, 40]}"), "integer or text"),
    (("pixel: [30, 40]", "pixel: [30, 700]"), r"landmarks\[2\] \(3\) pixel \[30, 700\] lies outside"),
    (("pixel: [530, 610]", "pixel: [1.0e+12, 1.0e+12]"), r"labels\[0\] \(D49\).*outside the 600 x 700"),
    (("pixel: [1, 2]", "pixel: [-0.6, 2]"), "outside"),
    (("nominal_resolution: 0.05", "free_thresh: 0.9"), "below occupied_thresh"),
])
def test_errors_name_the_field(layout_dir, edit, match):
    (layout_dir / "layout.yaml").write_text(GOOD.replace(*edit))
    with pytest.raises(InputError, match=match):
        load_layout(layout_dir / "layout.yaml")


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                    lambda c: st.lists(c, max_size=3) | st.dictionaries(
                        st.sampled_from(["image", "landmarks", "labels", "id", "pixel", "world",
                                         "name", "yaw_deg", "aliases", "free_thresh"]), c, max_size=4),
                    max_leaves=12))
def test_only_mapcal_errors_escape(layout_dir, doc):
    import yaml
    base = {"image": "floor.png"}
    if isinstance(doc, dict):
        base.update(doc)
    (layout_dir / "fuzz.yaml").write_text(yaml.safe_dump(base))
    with contextlib.suppress(MapcalError):
        load_layout(layout_dir / "fuzz.yaml")


def test_ids_equal_ignoring_case_are_refused_with_lines_and_both_ids(layout_dir):
    text = GOOD.replace("{id: 7, pixel: [1, 2]}", "{id: d49, pixel: [1, 2]}")
    (layout_dir / "layout.yaml").write_text(text)
    with pytest.raises(InputError) as err:
        load_layout(layout_dir / "layout.yaml")
    msg = str(err.value)
    d49_line = 1 + text.splitlines().index(next(ln for ln in text.splitlines() if "id: D49" in ln))
    assert f"labels[1] (line {d49_line + 1}): id 'd49' appears twice: it is the same id as labels[0] " \
        f"(line {d49_line}) 'D49'" in msg, msg


def test_landmark_lookup_follows_the_id_rule(layout_dir):
    (layout_dir / "layout.yaml").write_text(GOOD)
    lay = load_layout(layout_dir / "layout.yaml")
    assert lay.landmark("b2") is lay.landmark(" B2 ") is lay.landmarks[1]
    assert lay.landmark("B3") is None
