"""Small synthetic scenarios written by ``mapcal synth`` once per session (fast: ~1 s each)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mapcal.cli import main

#: Small buildings keep the suite fast; seeds chosen arbitrarily, not tuned.
SMALL = {"a": ["--seed", "7", "--width", "12", "--height", "9"],
         "b": ["--seed", "21", "--width", "14", "--height", "10", "--layout-kind", "blueprint",
               "--landmarks", "4"]}


def write_scenario(out: Path, args: list[str]) -> Path:
    """Run ``mapcal synth ARGS --out OUT`` and return OUT (fails the test on a non-zero exit)."""
    code = main(["synth", *args, "--out", str(out)])
    assert code == 0, f"mapcal synth {' '.join(args)} exited {code}"
    return out


@pytest.fixture(scope="session", params=sorted(SMALL))
def scenario(request, tmp_path_factory) -> Path:
    """A written small scenario folder (two variants: floormap / blueprint)."""
    return write_scenario(tmp_path_factory.mktemp(f"synth-{request.param}"), SMALL[request.param])
