"""The one id rule (mapcal.ids) and that every reader and the queries follow it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError
from mapcal.ids import duplicate_ids, fold_text, id_key, id_text
from mapcal.layout import load_layout
from mapcal.semantic.labels import labels_to_map, load_labels, save_labels
from mapcal.semantic.query import parse_route_query

_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=10)


@pytest.mark.parametrize(("value", "expected"), [
    (1, "1"), (np.int64(7), "7"), (2.0, "2"), (np.float32(3.0), "3"), (" 01 ", "1"), ("+4", "4"),
    ("1.0", "1"), ("1.5", "1.5"), ("D49", "D49"), ("  Lab 2 ", "Lab 2"), ("1e3", "1e3"),
])
def test_stored_form(value, expected):
    assert id_text(value) == expected


@pytest.mark.parametrize("value", ["", "   ", "\u200b", "\x00\t", "\ufeff\u200d", None, True, 1.5,
                                   float("nan"), [1], {"a": 1}])
def test_refused(value):
    with pytest.raises(InputError):
        id_text(value, "here")


@pytest.mark.parametrize(("a", "b"), [("D49", "d49"), ("Lab 2", "lab  2"), ("ＤＡ", "da"),
                                      ("Johnny\u2019s", "johnny's"), ("STRASSE", "straße")])
def test_same_id(a, b):
    assert id_key(a) == id_key(b)
    assert duplicate_ids([a, "other", b]) == (0, 2)


def test_different_ids():
    assert id_key("D49") != id_key("D4 9") and duplicate_ids(["1", "01x", "D49", "D50"]) is None


@settings(max_examples=200, deadline=None, derandomize=True)
@given(_text)
def test_key_is_a_fixed_point_and_stored_form_is_stable(text):
    key = id_key(text)
    assert fold_text(key) == key                 # folding twice changes nothing
    try:
        stored = id_text(text)
    except InputError:
        assert key == ""                          # only ids that fold to nothing are refused as text
        return
    assert key and id_text(stored) == stored      # reading the written form gives it back
    assert id_key(stored) == id_key(id_text(stored))


# ------------------------------------------------- layout -> calibrate's labels.yaml -> route

_layout_ids = st.lists(st.one_of(_text, st.integers(-5, 50)), min_size=1, max_size=5)


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    cv2.imwrite(str(d / "floor.png"), np.full((40, 60), 255, np.uint8))
    return d


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(_layout_ids)
def test_a_layout_the_reader_accepts_gives_a_labels_file_route_accepts(plan_dir, tmp_path_factory, ids):
    doc = {"image": "floor.png",
           "labels": [{"id": i, "pixel": [5 + k, 5 + k]} for k, i in enumerate(ids)]}
    path = plan_dir / "layout.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
    try:
        stored = [id_text(i) for i in ids]
        warranted = duplicate_ids(stored) is not None
    except InputError:
        warranted = True          # an id that is empty once folded
    try:
        layout = load_layout(path)
    except InputError as err:
        assert warranted and ("empty" in str(err) or "is the same id as" in str(err)), str(err)
        return
    assert not warranted
    labels = labels_to_map(layout.labels, np.eye(3))
    out = save_labels(labels, tmp_path_factory.mktemp("cal") / "labels.yaml")
    assert load_labels(out) == labels
    for lab in labels:   # and every id, in any case, routes to its own label
        assert parse_route_query(f"go to {lab.id.swapcase()}", labels).goal == lab
