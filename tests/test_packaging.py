"""The package list in pyproject.toml names every package in the tree (it is listed, not found)."""

from __future__ import annotations

import tomllib


def test_every_package_is_listed(repo_dir):
    listed = set(tomllib.loads((repo_dir / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.parent.relative_to(repo_dir).parts)
             for top in ("mapcal", "nav", "semantic") for p in (repo_dir / top).rglob("__init__.py")}
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"
    assert "mapcal.demo_scenario" in listed and (repo_dir / "maps/demo/layout.yaml").is_file()
