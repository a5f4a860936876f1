"""The --out guard and inputs that do not exist (yet): a cache folder, a mistyped file.

A missing input has no data to lose: a mistyped ``--layout`` must be reported as
not found (not as an --out conflict with its parent folder), and a ``--cache``
folder the command creates is judged as a folder (its own path), never as a file
whose parent folder would be protected. ``--out`` still may not be, contain or lie
inside such a path, and an existing cache folder keeps the folder rule.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mapcal.atomic import prepare_output
from mapcal.cli import main
from mapcal.errors import OutputError


def _free_map(folder: Path) -> Path:
    """A 40 x 40 free map (0.05 m/px) with its PGM, for a short route."""
    folder.mkdir(parents=True)
    (folder / "free.pgm").write_bytes(b"P5 40 40 255\n" + b"\xfe" * 1600)
    (folder / "map.yaml").write_text("image: free.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return folder / "map.yaml"


def test_a_missing_cache_folder_does_not_protect_its_parent(tmp_path):
    cache = tmp_path / "y" / "cacheN"
    (tmp_path / "y").mkdir()
    target = prepare_output(tmp_path / "y" / "routes" / "rN", inputs=[("--cache", cache)])
    assert target.path == (tmp_path / "y" / "routes" / "rN").resolve() and target.state == "absent"


def test_an_existing_cache_folder_is_judged_as_a_folder(tmp_path):
    cache = tmp_path / "y" / "cacheN"
    cache.mkdir(parents=True)
    prepare_output(tmp_path / "y" / "routes" / "rN", inputs=[("--cache", cache)])  # beside it: fine
    for out, what in [(cache, "is the folder"), (cache / "sub", "lies inside"),
                      (tmp_path / "y", "contains")]:
        with pytest.raises(OutputError, match=what):
            prepare_output(out, inputs=[("--cache", cache)], force=True)


@pytest.mark.parametrize("out, cache, what", [("c", "c", "is"), ("o", "o/cache", "contains"),
                                              ("c/deeper", "c", "lies inside")])
def test_out_may_not_overlap_the_path_of_a_missing_input(tmp_path, out, cache, what):
    with pytest.raises(OutputError, match=f"{what} the input --cache .*does not exist yet"):
        prepare_output(tmp_path / out, inputs=[("--cache", tmp_path / cache)], force=True)
    assert list(tmp_path.iterdir()) == []


def test_a_missing_input_file_beside_out_is_left_to_its_reader(tmp_path):
    target = prepare_output(tmp_path / "x1", inputs=[("--layout", tmp_path / "nope.yaml")])
    assert target.path == (tmp_path / "x1").resolve()


def test_cli_calibrate_with_a_missing_layout_says_not_found(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["calibrate", "--layout", "nope.yaml", "--sensor-map", "nope_map.yaml",
                 "--vlp", "nope.csv", "--slam", "nope.tum", "--out", "x1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "nope.yaml" in err and "not found" in err and "--out" not in err
    assert list(tmp_path.iterdir()) == []


def test_cli_route_with_a_cache_folder_still_to_create(tmp_path, capsys):
    map_yaml = _free_map(tmp_path / "maps")
    (tmp_path / "y").mkdir()
    cache, out = tmp_path / "y" / "cacheN", tmp_path / "y" / "routes" / "rN"
    code = main(["route", "--map", str(map_yaml), "--from", "0.2,0.2", "--to", "1.6,1.6",
                 "--cache", str(cache), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert (out / "route.csv").is_file() and cache.is_dir()
