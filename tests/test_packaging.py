"""The package list in pyproject.toml names every package in the tree (it is listed, not found)."""

from __future__ import annotations

import tomllib


def test_every_package_is_listed(repo_dir):
    listed = set(tomllib.loads((repo_dir / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(repo_dir).parts)
             for p in (repo_dir / "mapcal").rglob("__init__.py")}
    # nav/ and semantic/ live at the top of the repository but install as mapcal.nav / mapcal.semantic
    found |= {"mapcal." + ".".join(p.parent.relative_to(repo_dir).parts)
              for top in ("nav", "semantic") for p in (repo_dir / top).rglob("__init__.py")}
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"
    assert "mapcal.demo_scenario" in listed and (repo_dir / "maps/demo/layout.yaml").is_file()


def test_wheel_has_one_top_level_name(repo_dir, tmp_path):
    """The built wheel installs `mapcal` alone: nav/ and semantic/ go inside it."""
    import shutil
    import subprocess
    import sys
    import zipfile

    import pytest

    # build from a copy, so that setuptools' build/ and egg-info never land in the checkout
    src = tmp_path / "src"
    shutil.copytree(repo_dir, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis",
        "mapcal-demo", "test-artifacts"))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                            "-q", "-w", str(tmp_path), str(src)], capture_output=True, text=True)
    if build.returncode != 0 and "setuptools" in build.stderr and "No module named" in build.stderr:
        pytest.skip("setuptools is not installed in this environment, so no wheel can be built offline")
    assert build.returncode == 0, build.stderr[-2000:]
    (wheel,) = tmp_path.glob("mapcal-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == {"mapcal"}
    assert "mapcal/nav/costmap.py" in names and "mapcal/semantic/labels.py" in names
    assert "mapcal/docs/formats.md" in names  # `mapcal formats` works from the wheel
    # the editor's page ships as package data (mapcal edit works from a plain `pip install .`)
    assert {"mapcal/editor/static/index.html", "mapcal/editor/static/editor.js",
            "mapcal/editor/static/editor.css"} <= set(names)
    # the demo's ceiling-camera frames ship too (`mapcal demo --from-frames` from a wheel)
    assert {"mapcal/demo_scenario/camera/camera.yaml", "mapcal/demo_scenario/camera/leds.yaml",
            "mapcal/demo_scenario/camera/tilt.csv"} <= set(names)
    assert sum(n.startswith("mapcal/demo_scenario/camera/frames/") and n.endswith(".png")
               for n in names) == 24
