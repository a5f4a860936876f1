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

#: Every listed command (each must exist in the install).
PRESENT = list(cli.COMMANDS)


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


def test_an_absent_command_module_is_loud(monkeypatch):
    real_import = importlib.import_module

    def load(name: str, package: str | None = None):
        if name == "mapcal.cli.route":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real_import(name, package)

    monkeypatch.setattr(importlib, "import_module", load)
    with pytest.raises(RuntimeError, match="'route' command"):
        cli.command_modules()
