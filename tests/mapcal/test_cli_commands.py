"""The command table: every command loads (or fails loudly), and --help loads no heavy library."""

from __future__ import annotations

import importlib
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

import mapcal.cli as cli

HEAVY = ("cv2", "scipy", "matplotlib")

#: The commands whose module exists in this install (PENDING ones may not yet).
PRESENT = [name for name in cli.COMMANDS
           if name not in cli.PENDING or importlib.util.find_spec(f"mapcal.cli.{name}") is not None]


def _heavy_after_help(tmp_path: Path, argv: list[str]) -> dict[str, object]:
    """Run ``mapcal ARGV --help`` in a fresh interpreter; the heavy modules it imported."""
    code = ("import json, sys\nfrom mapcal.cli import main\n"
            f"try:\n    main({argv!r} + ['--help'])\nexcept SystemExit as exc:\n    status = exc.code\n"
            f"print(json.dumps({{'status': status, 'heavy': sorted({{m.split('.')[0] for m in sys.modules}}"
            f" & set({HEAVY!r}))}}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=tmp_path)        # not the checkout: the installed package is imported
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [[]] + [[name.replace("_", "-")] for name in PRESENT])
def test_help_imports_no_opencv_scipy_or_matplotlib(tmp_path, argv):
    got = _heavy_after_help(tmp_path, argv)
    assert got == {"status": 0, "heavy": []}, f"mapcal {' '.join(argv)} --help: {got}"


def test_every_present_command_is_registered():
    parser = cli.build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert len(choices) == len(cli.command_modules()) == len(PRESENT)   # one command per module
    assert set(cli.COMMANDS) - set(PRESENT) <= cli.PENDING


def test_a_command_module_that_fails_to_import_is_loud(monkeypatch):
    real = importlib.import_module

    def broken(name: str, package: str | None = None):
        if name == "mapcal.cli.info":
            raise ImportError("No module named 'something_info_needs'")
        return real(name, package)

    monkeypatch.setattr(importlib, "import_module", broken)
    with pytest.raises(RuntimeError, match=r"installed incompletely: the 'info' command module "
                                           r"mapcal\.cli\.info cannot be imported"):
        cli.build_parser()


def test_only_pending_commands_may_be_absent(monkeypatch):
    real_find, real_import = importlib.util.find_spec, importlib.import_module
    pending = sorted(cli.PENDING)[0]

    def find(name: str, package: str | None = None):
        return None if name in (f"mapcal.cli.{pending}", "mapcal.cli.route") else real_find(name, package)

    def load(name: str, package: str | None = None):
        if name in (f"mapcal.cli.{pending}", "mapcal.cli.route"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real_import(name, package)

    monkeypatch.setattr(importlib.util, "find_spec", find)
    monkeypatch.setattr(importlib, "import_module", load)
    with pytest.raises(RuntimeError, match="'route' command"):   # a shipped command: loud
        cli.command_modules()
    monkeypatch.setattr(cli, "COMMANDS", tuple(n for n in cli.COMMANDS if n != "route"))
    names = [m.__name__ for m in cli.command_modules()]             # a pending one: skipped
    assert f"mapcal.cli.{pending}" not in names and "mapcal.cli.info" in names
