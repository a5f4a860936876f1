"""numba start-up: a route from the cache needs no kernel; the preload thread loads them."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings

import pytest

from mapcal.gridmap import save_map
from mapcal.nav.jit import native_kernels
from mapcal.nav.route import plan_route


def test_cache_hit_in_a_fresh_process_does_not_import_numba(tmp_path, office_map):
    save_map(office_map, tmp_path / "map.yaml")
    first = plan_route(office_map, (0.0, -1.0), (3.5, -1.0), cache_dir=tmp_path / "cache")
    script = textwrap.dedent(f"""
        import sys
        from mapcal.gridmap import load_map
        from mapcal.nav.route import plan_route
        r = plan_route(load_map({str(tmp_path / 'map.yaml')!r}), (0.0, -1.0), (3.5, -1.0),
                       cache_dir={str(tmp_path / 'cache')!r})
        print(r.cost, "numba" in sys.modules)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, check=True).stdout.split()
    assert float(out[0]) == first.cost and out[1] == "False"


def test_preload_thread_loads_numba_in_a_fresh_process(tmp_path):
    """With the numba kernels (no C extension, or MAPCAL_KERNELS=numba) the thread loads numba."""
    script = textwrap.dedent("""
        import sys
        from mapcal.nav.jit import preload_in_background
        thread = preload_in_background()
        thread.join()
        print("numba" in sys.modules, preload_in_background() is None)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, check=True,
                         env={**os.environ, "MAPCAL_KERNELS": "numba"}).stdout.split()
    assert out == ["True", "True"]


def test_a_bad_request_exits_2_while_the_preload_runs(tmp_path):
    """An early error waits for the preload thread instead of aborting under it (it was exit 134)."""
    script = textwrap.dedent("""
        from mapcal.nav.jit import preload_in_background
        thread = preload_in_background()
        print(thread is None or not thread.daemon)
        raise SystemExit(2)
    """)
    for _ in range(3):
        run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             cwd=tmp_path)
        assert (run.returncode, run.stdout.split()) == (2, ["True"]), run.stderr
    cli = subprocess.run([sys.executable, "-m", "mapcal", "route", "--map",
                          str(tmp_path / "missing.yaml"), "--from", "0,0", "--to", "1,1"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert cli.returncode == 2 and cli.stderr.count("\n") == 1, cli.stderr


def test_an_unknown_kernel_choice_in_the_environment_warns(monkeypatch):
    try:
        for value, warns in (("bogus", True), ("NATIVE", False), ("auto", False), ("", False)):
            monkeypatch.setenv("MAPCAL_KERNELS", value)
            native_kernels.cache_clear()
            if warns:
                with pytest.warns(UserWarning, match="MAPCAL_KERNELS='bogus'.*auto"):
                    native_kernels()
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")
                    native_kernels()
        monkeypatch.setenv("MAPCAL_KERNELS", "numba")
        native_kernels.cache_clear()
        assert native_kernels() is None   # switched off
    finally:
        monkeypatch.delenv("MAPCAL_KERNELS")
        native_kernels.cache_clear()
