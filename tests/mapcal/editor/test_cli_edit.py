"""``mapcal edit`` as a user runs it: one URL line on stdout, served until SIGTERM / Ctrl-C, exit 0."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

URL_LINE = re.compile(r"^mapcal edit: http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_-]{22,})$")


def _start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    # run from tmp_path: the checkout's folders must not shadow the installed package
    return subprocess.Popen([sys.executable, "-m", "mapcal", "edit", *args, "--no-browser"], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT])
def test_serves_until_signal_and_exits_0(demo_layout, stop):
    proc = _start([str(demo_layout)], demo_layout.parent.parent)
    try:
        line = proc.stdout.readline().rstrip("\n")
        match = URL_LINE.match(line)
        assert match, line
        port, token = match.groups()
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/layout?token={token}", timeout=10) as resp:
            assert json.load(resp)["image_size"] == [724, 495]
        proc.send_signal(stop)
        out, err = proc.communicate(timeout=10)
    finally:
        proc.kill() if proc.poll() is None else None
    assert proc.returncode == 0, err
    assert out == ""  # the URL line was the only stdout line
    assert "Traceback" not in err
    assert sorted(p.name for p in demo_layout.parent.iterdir()) == ["floor.png", "layout.yaml"]


def test_new_layout_needs_an_image(tmp_path):
    proc = _start([str(tmp_path / "new.yaml")], tmp_path)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 2 and out == ""
    assert err.startswith("error: ") and "--image" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "new.yaml").exists()
