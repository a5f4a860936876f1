"""Atomic output folders: all or nothing, refusals, ordinary permissions."""

from __future__ import annotations

import os
import stat

import pytest

from mapcal.atomic import MARKER, atomic_output_dir, atomic_write_bytes
from mapcal.errors import OutputError


def test_success_moves_folder_into_place(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out) as tmp:
        (tmp / "a.txt").write_text("a")
        assert not out.exists()
    assert (out / "a.txt").read_text() == "a"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_failure_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), atomic_output_dir(out) as tmp:
        (tmp / "a.txt").write_text("a")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_non_empty_folder_needs_force(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(OutputError, match="--force"), atomic_output_dir(out):
        pass
    with pytest.raises(OutputError, match="mapcal wrote"), atomic_output_dir(out, force=True):
        pass  # not a folder of ours
    (out / "old.txt").unlink()
    with atomic_output_dir(out) as tmp:
        (tmp / "first.txt").write_text("first")
    with atomic_output_dir(out, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "new.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_file_in_the_way_is_refused(tmp_path):
    (tmp_path / "out").write_text("x")
    with pytest.raises(OutputError, match="not a folder"), atomic_output_dir(tmp_path / "out"):
        pass


def test_outputs_get_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_output_dir(tmp_path / "out") as tmp:
            atomic_write_bytes(tmp / "f.bin", b"x")
        assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o755
        assert stat.S_IMODE((tmp_path / "out" / "f.bin").stat().st_mode) == 0o644
    finally:
        os.umask(old)
