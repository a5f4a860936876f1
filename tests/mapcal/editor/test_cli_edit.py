"""``mapcal edit`` as a user runs it: one URL line on stdout, served until SIGTERM / Ctrl-C, exit 0."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

URL_LINE = re.compile(r"^mapcal edit: http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_-]{22,})$")


def _start(args: list[str], cwd: Path, browser: bool = False) -> subprocess.Popen[str]:
    # run from tmp_path: the checkout's folders must not shadow the installed package
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.Popen([sys.executable, "-m", "mapcal", "edit", *args,
                             *([] if browser else ["--no-browser"])], cwd=cwd, env=env,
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


def test_without_a_display_no_browser_is_started(demo_layout):
    """On a headless robot (no DISPLAY) the URL is printed with an ssh hint; nothing else on stdout."""
    proc = _start([str(demo_layout)], demo_layout.parent.parent, browser=True)
    try:
        port, _ = URL_LINE.match(proc.stdout.readline().rstrip("\n")).groups()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
    finally:
        proc.kill() if proc.poll() is None else None
    assert proc.returncode == 0 and out == ""
    assert f"ssh -L {port}:127.0.0.1:{port}" in err


def test_new_layout_needs_an_image(tmp_path):
    proc = _start([str(tmp_path / "new.yaml")], tmp_path)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 2 and out == ""
    assert err.startswith("error: ") and "--image" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "new.yaml").exists()


def test_edit_starts_without_the_heavy_libraries(tmp_path):
    """`mapcal edit` registers only its own command: no SciPy, Matplotlib or planners are imported
    (what keeps its start-up well under a second; the timing itself is not asserted here)."""
    code = ("import sys\n"
            "from mapcal.cli import main\n"
            "try:\n    main(['edit', '--help'])\nexcept SystemExit:\n    pass\n"
            "import mapcal.editor.server\n"
            "print(sorted(m for m in ('scipy', 'matplotlib', 'ompl', 'mapcal.calibrate', 'mapcal.nav')"
            " if m in sys.modules))\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         check=False)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1] == "[]"


def test_other_commands_still_register(tmp_path):
    from mapcal.cli import build_parser, command_module

    assert command_module("edit") == "edit" and command_module("bag-info") == "bag_info"
    assert command_module("nope") is None
    full = build_parser()
    names = set(full._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    assert {"edit", "calibrate", "info"} <= names
    assert set(build_parser("edit")._subparsers._group_actions[0].choices) == {"edit"}  # type: ignore[union-attr]
