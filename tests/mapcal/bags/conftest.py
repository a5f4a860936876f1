"""Synthetic recordings with ground truth, written once per session by ``mapcal synth --bag-format``."""

from __future__ import annotations

from pathlib import Path

import pytest

from mapcal.cli import main

#: A small building (fast), a clock offset far from the synth's own ±0.2 s.
SYNTH_ARGS = ["--seed", "3", "--width", "12", "--height", "9", "--time-offset", "1.37"]


@pytest.fixture(scope="session", params=["ros1", "mcap"])
def synth_bag(request, tmp_path_factory) -> Path:
    """A scenario folder holding recording.bag (ros1) or recording/ (mcap)."""
    out = tmp_path_factory.mktemp(f"bag-{request.param}") / "scenario"
    assert main(["synth", *SYNTH_ARGS, "--bag-format", request.param, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def bags_dir(shared_dir: Path) -> Path:
    """../shared/data/bags (the real recordings); skips when absent."""
    d = shared_dir / "data" / "bags"
    if not d.is_dir():
        pytest.skip("../shared/data/bags (real ROS bags) is not present")
    return d
