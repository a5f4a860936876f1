"""The editor's layout API: what GET shows, what PUT saves, and that it validates as calibrate does."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mapcal.editor.document import LayoutDocument, layout_yaml
from mapcal.errors import InputError, LayoutFieldError, MapcalError
from mapcal.layout import LAYOUT_KEYS, load_layout


def test_get_shows_the_layout_keys_and_image_size(demo_layout):
    got = LayoutDocument(demo_layout).read()
    assert set(got) == set(LAYOUT_KEYS) | {"image_size"}
    assert got["image_size"] == [724, 495]  # floor.png, read independently below
    h, w = cv2.imread(str(demo_layout.parent / "floor.png"), cv2.IMREAD_UNCHANGED).shape[:2]
    assert got["image_size"] == [w, h]
    raw = yaml.safe_load(demo_layout.read_text())
    assert got["landmarks"] == raw["landmarks"] and got["labels"] == raw["labels"]
    assert got["nominal_resolution"] == 0.03 and got["image"] == "floor.png"


def test_round_trip_keeps_the_layout(demo_layout):
    doc = LayoutDocument(demo_layout)
    before = load_layout(demo_layout)
    header = demo_layout.read_text().splitlines()[0]
    doc.save(doc.read())
    after = load_layout(demo_layout)
    assert after.landmarks == before.landmarks and after.labels == before.labels
    assert (after.nominal_resolution, after.occupied_thresh, after.free_thresh) == \
        (before.nominal_resolution, before.occupied_thresh, before.free_thresh)
    assert demo_layout.read_text().splitlines()[0] == header  # leading comment kept


def test_saved_file_is_what_was_sent(demo_layout):
    doc = LayoutDocument(demo_layout)
    data = doc.read()
    data["landmarks"].append({"id": 7, "pixel": [10.25, 0.00001], "world": [1e-5, 2.5]})
    data["labels"].append({"id": "K1", "pixel": [700, 400], "yaw_deg": 45, "aliases": ["kitchen"]})
    doc.save(data)
    text = demo_layout.read_text()
    assert "e-" not in text  # plain decimals, which every YAML reader takes as floats
    saved = yaml.safe_load(text)
    assert saved["landmarks"][-1] == {"id": 7, "pixel": [10.25, 0.00001], "world": [0.00001, 2.5]}
    assert saved["labels"][-1] == {"id": "K1", "pixel": [700, 400], "yaw_deg": 45, "aliases": ["kitchen"]}
    lay = load_layout(demo_layout)
    assert lay.landmark(7).world == (1e-5, 2.5, 0.0)


@pytest.mark.parametrize(("edit", "field", "match"), [
    (lambda d: d["landmarks"].append({"id": 1, "pixel": [5, 5]}), "landmarks[3].id", "appears twice"),
    (lambda d: d["labels"][2].update(id="R301"), "labels[2].id", "appears twice"),
    (lambda d: d["landmarks"][1].update(pixel=[724, 10]), "landmarks[1].pixel", "outside the 724 x 495"),
    (lambda d: d["labels"][0].update(pixel=[-1, 10]), "labels[0].pixel", "outside"),
    (lambda d: d["landmarks"][0].update(world=["a", 2]), "landmarks[0].world", "numbers"),
    (lambda d: d["labels"][1].update(yaw_deg="north"), "labels[1].yaw_deg", "degrees"),
    (lambda d: d["labels"][1].update(aliases=[None]), "labels[1].aliases", "names"),
    (lambda d: d["labels"][1].update(colour="red"), "labels[1]", "unknown key"),
    (lambda d: d.update(free_thresh=0.9), "free_thresh", "below occupied_thresh"),
    (lambda d: d.update(nominal_resolution=0), "nominal_resolution", "> 0"),
    (lambda d: d.update(image="other.png"), "image", "not the plan"),
    (lambda d: d.update(image_size=[1, 1]), "image_size", "not the plan"),
    (lambda d: d.update(colour="red"), "colour", "unknown key"),
    (lambda d: d["landmarks"][0].pop("pixel"), "landmarks[0].pixel", "needs both"),
    (lambda d: d["landmarks"][0].update(id=True), "landmarks[0].id", "integer or text"),
])
def test_invalid_layouts_name_the_field_and_leave_the_file(demo_layout, edit, field, match):
    doc = LayoutDocument(demo_layout)
    before = demo_layout.read_bytes()
    data = doc.read()
    edit(data)
    with pytest.raises(LayoutFieldError, match=match) as info:
        doc.save(data)
    assert info.value.field == field
    assert demo_layout.read_bytes() == before


# Layout-like documents, mostly valid, sometimes not, for the "same verdict as calibrate" property.
_ids = st.one_of(st.integers(-3, 12), st.sampled_from(["A", "a", " 1 ", "D49", "", "2.0"]), st.booleans())
_px = st.lists(st.one_of(st.floats(-2, 60, allow_nan=False), st.just(float("nan")), st.text(max_size=2)),
               min_size=1, max_size=3)
_landmark = st.fixed_dictionaries({"id": _ids, "pixel": _px}, optional={
    "world": st.one_of(st.none(), st.lists(st.floats(-5, 5), min_size=1, max_size=4))})
_label = st.fixed_dictionaries({"id": _ids, "pixel": _px},
                               optional={"yaw_deg": st.one_of(st.none(), st.floats(-400, 400),
                                                              st.text(max_size=2)),
                                         "name": st.one_of(st.text(max_size=4), st.integers()),
                                         "aliases": st.lists(st.text(max_size=3), max_size=2)})
_layout = st.fixed_dictionaries(
    {"image": st.just("plan.png"), "landmarks": st.lists(_landmark, max_size=3),
     "labels": st.lists(_label, max_size=3)},
    optional={"free_thresh": st.one_of(st.none(), st.floats(0, 1)),
              "occupied_thresh": st.one_of(st.none(), st.floats(0, 1)),
              "nominal_resolution": st.one_of(st.none(), st.floats(-1, 1)),
              "colour": st.none()})


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_layout)
def test_editor_accepts_exactly_what_load_layout_accepts(tmp_path, data):
    """Independent truth: load_layout (what calibrate runs) on the same content written as YAML."""
    folder = tmp_path / "prop"
    folder.mkdir(exist_ok=True)
    cv2.imwrite(str(folder / "plan.png"), np.full((40, 50), 255, np.uint8))
    (folder / "truth.yaml").write_text(yaml.safe_dump(data))
    (folder / "edit.yaml").write_text(yaml.safe_dump({"image": "plan.png"}))
    try:
        load_layout(folder / "truth.yaml")
        truth_ok = True
    except MapcalError:
        truth_ok = False
    doc = LayoutDocument(folder / "edit.yaml")
    before = (folder / "edit.yaml").read_bytes()
    try:
        doc.save(copy.deepcopy(data))
        editor_ok = True
    except LayoutFieldError:
        editor_ok = False
    assert editor_ok == truth_ok
    if editor_ok:  # and what it saved loads to the same layout
        a, b = load_layout(folder / "truth.yaml"), load_layout(folder / "edit.yaml")
        assert (a.landmarks, a.labels, a.free_thresh) == (b.landmarks, b.labels, b.free_thresh)
    else:
        assert (folder / "edit.yaml").read_bytes() == before


def test_new_layout_is_created_with_image(tmp_path):
    plan = tmp_path / "plans" / "level2.png"
    plan.parent.mkdir()
    cv2.imwrite(str(plan), np.full((30, 40), 255, np.uint8))
    target = tmp_path / "layout.yaml"
    doc = LayoutDocument(target, plan)
    assert target.is_file()
    got = doc.read()
    assert got["image"] == "plans/level2.png" and got["image_size"] == [40, 30]
    assert got["landmarks"] == [] and got["labels"] == []
    lay = load_layout(target)
    assert lay.width == 40 and lay.landmarks == ()


def test_missing_layout_without_image_is_an_error(tmp_path):
    with pytest.raises(InputError, match="give --image"):
        LayoutDocument(tmp_path / "nope.yaml")
    assert not (tmp_path / "nope.yaml").exists()


def test_image_option_must_match_an_existing_layout(demo_layout, tmp_path):
    other = tmp_path / "other.png"
    cv2.imwrite(str(other), np.zeros((5, 5), np.uint8))
    with pytest.raises(InputError, match="not --image"):
        LayoutDocument(demo_layout, other)
    LayoutDocument(demo_layout, demo_layout.parent / "floor.png")  # the same image is fine


def test_invalid_existing_layout_is_refused_as_calibrate_refuses_it(demo_layout):
    demo_layout.write_text(demo_layout.read_text().replace("id: 2\n", "id: 1\n"))
    with pytest.raises(InputError, match="appears twice") as ours:
        LayoutDocument(demo_layout)
    with pytest.raises(InputError) as theirs:
        load_layout(demo_layout)
    assert str(ours.value) == str(theirs.value)


def test_layout_yaml_drops_unset_optional_keys():
    text = layout_yaml({"image": "p.png", "nominal_resolution": None, "free_thresh": 0.196,
                        "landmarks": [{"id": 1, "pixel": [1.0, 2.0], "world": None}],
                        "labels": [{"name": "x", "id": "A", "pixel": [1, 2], "yaw_deg": None}]}).decode()
    assert "null" not in text and "nominal_resolution" not in text
    assert yaml.safe_load(text)["labels"] == [{"id": "A", "name": "x", "pixel": [1, 2]}]
    assert json.dumps(yaml.safe_load(text))  # plain data


def test_pgm_plans_are_served_as_png(tmp_path: Path):
    from mapcal.editor.app import EditorApp

    plan = np.zeros((12, 20), np.uint8)
    plan[3:5, 2:9] = 200
    cv2.imwrite(str(tmp_path / "plan.pgm"), plan)
    (tmp_path / "layout.yaml").write_text("image: plan.pgm\n")
    app = EditorApp(LayoutDocument(tmp_path / "layout.yaml"))
    reply = app.handle("GET", "/api/image", {"X-Mapcal-Token": app.token}, lambda n: b"")
    assert reply.status == 200 and reply.content_type == "image/png"
    back = cv2.imdecode(np.frombuffer(reply.body, np.uint8), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(back, plan)


def test_no_save_after_close(demo_layout):
    from mapcal.errors import OutputError

    doc = LayoutDocument(demo_layout)
    data = doc.read()
    before = demo_layout.read_bytes()
    doc.close()
    with pytest.raises(OutputError, match="stopping"):
        doc.save(data)
    assert demo_layout.read_bytes() == before


@pytest.mark.parametrize("value", [5e-324, 1e-20, 1.5e-7, 0.1, 1e300, 123456789.125])
def test_saved_numbers_are_plain_decimals_that_read_back_exactly(value):
    text = layout_yaml({"image": "p.png", "free_thresh": value}).decode("utf-8")
    line = next(ln for ln in text.splitlines() if ln.startswith("free_thresh:"))
    assert "e" not in line.split(":", 1)[1].lower() and yaml.safe_load(text)["free_thresh"] == value
