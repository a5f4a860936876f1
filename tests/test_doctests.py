"""The examples in the docstrings run and give what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["mapcal.gridmap", "mapcal.ids", "mapcal.keypoints", "mapcal.layout", "mapcal.transform",
           "mapcal.yamlio", "mapcal.robust", "mapcal.warp", "mapcal.warp.classes", "mapcal.semantic.labels",
           "mapcal.semantic.query", "mapcal.time_offset"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} failed"
