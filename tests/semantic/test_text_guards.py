"""Issue 10 in semantic: lone surrogates, binary or endless stdin, huge GeoJSON requests."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mapcal.cli import main
from mapcal.errors import InputError
from mapcal.jobs.export import check_route_graph_size
from mapcal.jobs.navigate import LongLine, bounded_lines

SURROGATE_LABELS = 'frame: map\nlabels:\n  - {id: A, name: "bad \\uD800 name", pose: [0.0, 1.0]}\n'


def _navigate(files: dict[str, Path], stdin: bytes, env: dict[str, str] | None = None
              ) -> subprocess.CompletedProcess[bytes]:
    cmd = [sys.executable, "-P", "-m", "mapcal", "navigate", "--map", str(files["map"]),
           "--labels", str(files["labels"]), "--from", "0,1"]
    return subprocess.run(cmd, input=stdin, capture_output=True, timeout=300, check=False,
                          env={**os.environ, **(env or {})})


def test_lone_surrogate_in_a_label_is_one_error(office_files, tmp_path, capsys):
    office_files["labels"].write_text(SURROGATE_LABELS)
    proc = _navigate(office_files, b"A\n")
    assert proc.returncode == 2 and proc.stderr.count(b"\n") == 1 and b"surrogate" in proc.stderr
    code = main(["export", str(office_files["map"]), "--format", "geojson", "--labels",
                 str(office_files["labels"]), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "surrogate" in err and not (tmp_path / "out").exists()


def test_binary_stdin_under_strict_utf8_does_not_crash(office_files):
    proc = _navigate(office_files, b"\xff\xfe\x00garbage\nD50\nq\n",
                     env={"PYTHONIOENCODING": "utf-8:strict"})
    assert proc.returncode == 0, proc.stderr
    assert b"Traceback" not in proc.stderr and b"D50" in proc.stdout


def test_long_line_is_skipped_with_bounded_reading():
    text = b"D50\n" + b"x" * 3_000_000 + b"\nq\n"
    lines = list(bounded_lines(io.BytesIO(text), 500))
    assert lines[0] == "D50\n" and isinstance(lines[1], LongLine) and lines[2] == "q\n"
    assert len(lines) == 3


def test_long_line_session_goes_on(office_files):
    proc = _navigate(office_files, b"y" * 2_000_000 + b"\nD50\n")
    assert proc.returncode == 0
    assert b"more than 500 characters" in proc.stderr and b"D50" in proc.stdout


def test_route_graph_size_is_checked_before_any_work(office_files, tmp_path, capsys, monkeypatch):
    import mapcal.semantic.export as sem_export

    check_route_graph_size(21845)
    with pytest.raises(InputError, match="65535"):
        check_route_graph_size(21846)   # 25000 labels took 63 s and 6.7 GB before this check
    monkeypatch.setattr(sem_export, "MAX_ROUTE_ID", 30)   # the same rule on a small file
    d = tmp_path / "many"
    d.mkdir()
    body = "".join(f"  - {{id: L{i}, pose: [0.0, 1.0]}}\n" for i in range(11))
    (d / "labels.yaml").write_text("labels:\n" + body)
    (office_files["map"].parent / "map.pgm").unlink()   # the map is never read
    code = main(["export", str(office_files["map"]), "--format", "geojson", "--labels",
                 str(d / "labels.yaml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "11 labels" in err and not (tmp_path / "out").exists()


def test_export_radius_options_are_bounded(office_files, tmp_path, capsys):
    code = main(["export", str(office_files["map"]), "--format", "ros1", "--inflation-radius",
                 "1000", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "--inflation-radius" in err and not (tmp_path / "out").exists()
