"""Shared pytest fixtures.

``shared_dir`` points at the project's shared data folder (``../shared`` beside
the clone, as CI lays it out). Tests that need real data take this fixture and
are skipped, with the reason, when the folder is absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _find_shared() -> Path | None:
    env = os.environ.get("MAPCAL_SHARED")
    candidates = [Path(env)] if env else []
    candidates += [REPO.parent / "shared", REPO.parent.parent / "shared"]
    for cand in candidates:
        if (cand / "data").is_dir():
            return cand
    return None


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The shared data folder (``../shared``); skips the test when it is absent."""
    found = _find_shared()
    if found is None:
        pytest.skip("../shared (real ROS maps and reference data) is not beside this clone")
    return found


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    """The repository root."""
    return REPO
