"""The README's Python API example runs as written (in a temporary folder)."""

from __future__ import annotations

import re


def test_python_api_example_runs(repo_dir, tmp_path, monkeypatch, capsys):
    text = (repo_dir / "README.md").read_text(encoding="utf-8")
    match = re.search(r"<!-- python-api-example -->\s*```python\n(.*?)```", text, re.S)
    assert match, "README.md has no python-api-example block"
    monkeypatch.chdir(tmp_path)
    exec(compile(match.group(1), "README.md:python-api-example", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("lsq/") and "RMS residual" in out[0]
    assert out[1].split()[0] == "True" and out[1].split()[2] == "True"
    assert (tmp_path / "api-demo" / "calibration.yaml").is_file()
