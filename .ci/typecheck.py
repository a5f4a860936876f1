#!/usr/bin/env python3
"""Run mypy on mapcal as it installs: ``mapcal``, ``mapcal.nav`` and ``mapcal.semantic``.

The repository keeps ``nav/`` and ``semantic/`` at the top and setuptools maps them into
the one namespace (``[tool.setuptools.package-dir]`` in pyproject.toml). mypy resolves
modules from directories only and knows nothing of that mapping, so this script builds the
installed layout as a tree of symbolic links under ``build/mypy-tree/`` (read from the same
pyproject table, so the two cannot drift), runs mypy on it with the ``[tool.mypy]``
configuration and prints every message with its repository path (``nav/route.py``, not
``build/mypy-tree/mapcal/nav/route.py``). Extra arguments go to mypy. The exit status is
mypy's.

Usage: ``python .ci/typecheck.py`` from anywhere, inside a venv that has mypy.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TREE = ROOT / "build" / "mypy-tree"


def build_tree() -> dict[str, str]:
    """Link the installed layout under TREE; return {tree prefix: repository prefix}."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    package_dir: dict[str, str] = config["tool"]["setuptools"].get("package-dir", {})
    if TREE.exists():
        shutil.rmtree(TREE)
    top = TREE / "mapcal"
    top.mkdir(parents=True)
    for entry in sorted((ROOT / "mapcal").iterdir()):
        if entry.name != "__pycache__":
            (top / entry.name).symlink_to(entry)
    prefixes = {f"{top.relative_to(ROOT)}/": "mapcal/"}
    for name, source in package_dir.items():
        parts = name.split(".")
        if parts[0] != "mapcal" or not list((ROOT / source).glob("*.py")):
            continue  # data-only packages (the demo scenario) have nothing to check
        link = TREE.joinpath(*parts)
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(ROOT / source, target_is_directory=True)
        prefixes[f"{link.relative_to(ROOT)}/"] = f"{source.rstrip('/')}/"
    return prefixes


def main(argv: list[str]) -> int:
    prefixes = build_tree()
    env = dict(os.environ, MYPYPATH=str(TREE))
    command = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"), *argv]
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    # Longest prefix first, so mapcal/nav/ is rewritten before mapcal/.
    order = sorted(prefixes, key=len, reverse=True)
    for line in done.stdout.splitlines():
        for prefix in order:
            if line.startswith(prefix):
                line = prefixes[prefix] + line[len(prefix):]
                break
        print(line)
    sys.stderr.write(done.stderr)
    return done.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
