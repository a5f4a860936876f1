"""Every command of the README's example block runs as written, on the demo's outputs."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path


def _commands(readme: str) -> list[str]:
    match = re.search(r"<!-- readme-examples -->\s*```bash\n(.*?)```", readme, re.DOTALL)
    assert match, "README.md has no readme-examples block"
    joined = match.group(1).replace("\\\n", " ")
    return [line.strip() for line in joined.splitlines() if line.strip()]


def test_readme_examples_run_as_written(repo_dir: Path, tmp_path: Path) -> None:
    commands = _commands((repo_dir / "README.md").read_text(encoding="utf-8"))
    assert commands[0] == "mapcal demo", "the block starts by making the demo outputs"
    assert not any(re.search(r"\b[ML]\.yaml\b", c) for c in commands), "placeholder file names"
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    for command in commands:
        run = subprocess.run(["bash", "-o", "pipefail", "-c", command], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, f"{command}\n{run.stderr[-2000:]}"
        if "--json" in command and "navigate" not in command:
            assert json.loads(run.stdout)["reachable"] is True
    assert (tmp_path / "route-d49" / "route.json").is_file()
    assert (tmp_path / "graph" / "route_graph.geojson").is_file()
