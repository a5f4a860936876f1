"""The one --out guard (DESIGN 5): never lose a user's data.

The reproductions of issue 10: ``--force`` onto the inputs' folder or a parent,
an empty ``--out``, the current folder, a folder mapcal did not write, two runs
to one new ``--out``, links, long names, read-only folders; and a property
test that places ``--out`` anywhere relative to the inputs and checks that the
inputs stay byte-identical.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mapcal.atomic import MARKER, atomic_output_dir, prepare_output, with_images
from mapcal.cli import main
from mapcal.errors import InputError, OutputError


def _tree(root: Path) -> dict[str, str]:
    """Every file below ``root`` (relative path -> SHA-256); links recorded as links."""
    out: dict[str, str] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink():
            out[rel] = "link:" + os.readlink(p)
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[rel] = "dir"
    return out


@pytest.fixture
def inputs(tmp_path: Path) -> dict[str, Path]:
    """A map YAML with its image in data/maps/, labels in data/, params in cfg/."""
    maps = tmp_path / "data" / "maps"
    maps.mkdir(parents=True)
    (maps / "floor.pgm").write_bytes(b"P5 2 2 255\n\x00\xfe\xfe\x00")
    (maps / "map.yaml").write_text("image: floor.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                   "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    (tmp_path / "data" / "labels.yaml").write_text("frame: map\nlabels: []\n")
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "p.yaml").write_text("robot_radius: 0.2\n")
    return {"map": maps / "map.yaml", "labels": tmp_path / "data" / "labels.yaml",
            "params": tmp_path / "cfg" / "p.yaml"}


def _guard_inputs(inputs: dict[str, Path]) -> list[tuple[str, Path]]:
    return [*with_images("--map", inputs["map"]), ("--labels", inputs["labels"]),
            ("--params", inputs["params"])]


@pytest.mark.parametrize("where", ["data/maps", "data", ".", "data/maps/sub", "cfg",
                                   "data/maps/../maps", "cfg/new/deeper"])
def test_out_overlapping_an_input_folder_is_refused_even_with_force(tmp_path, inputs, where,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path / "data")
    before = _tree(tmp_path)
    with pytest.raises(OutputError, match="input|current folder"):
        prepare_output(tmp_path / where, inputs=_guard_inputs(inputs), force=True)
    assert _tree(tmp_path) == before


def test_image_named_in_the_yaml_counts_as_an_input(tmp_path, inputs):
    img_dir = tmp_path / "images"
    img_dir.mkdir()
    (img_dir / "floor.pgm").write_bytes((inputs["map"].parent / "floor.pgm").read_bytes())
    inputs["map"].write_text(inputs["map"].read_text().replace("floor.pgm", "../../images/floor.pgm"))
    with pytest.raises(OutputError, match="--map's image"):
        prepare_output(img_dir, inputs=with_images("--map", inputs["map"]), force=True)


def test_cli_route_force_onto_its_inputs_folder_keeps_them(tmp_path, inputs, capsys):
    before = _tree(tmp_path)
    code = main(["route", "--map", str(inputs["map"]), "--to", "0.05,0.05", "--from", "0.01,0.01",
                 "--out", str(inputs["map"].parent), "--force"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "folder of the input --map" in err
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("out", ["", " ", ".", "..", "/"])
def test_empty_current_parent_and_root_are_refused(tmp_path, monkeypatch, out):
    sub = tmp_path / "w"
    sub.mkdir()
    (sub / "mine.txt").write_text("keep")
    monkeypatch.chdir(sub)
    with pytest.raises(OutputError, match="empty|current folder"):
        prepare_output(out, force=True)
    assert (sub / "mine.txt").read_text() == "keep"


def test_cli_empty_out_with_force_exits_2(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.txt").write_text("keep")
    code = main(["synth", "--width", "9", "--height", "7", "--out", "", "--force"])
    assert code == 2 and "empty" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


def test_force_refuses_a_folder_mapcal_did_not_write(tmp_path):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "a.jpg").write_bytes(b"x")
    with pytest.raises(OutputError, match=MARKER):
        prepare_output(out, force=True)
    assert (out / "a.jpg").read_bytes() == b"x"


def test_second_run_to_the_same_new_out_does_not_replace_the_first(tmp_path):
    out = tmp_path / "out"
    first = prepare_output(out)
    second = prepare_output(out)  # both checked while the folder does not exist yet
    with atomic_output_dir(first) as tmp:
        (tmp / "who").write_text("first")
    with pytest.raises(OutputError, match="appeared"), atomic_output_dir(second) as tmp:
        (tmp / "who").write_text("second")
    assert (out / "who").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_empty_folder_filled_meanwhile_is_not_replaced(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    target = prepare_output(out)
    (out / "user.txt").write_text("mine")
    with pytest.raises(OutputError, match="appeared"), atomic_output_dir(target) as tmp:
        (tmp / "x").write_text("x")
    assert [p.name for p in out.iterdir()] == ["user.txt"]


def test_force_folder_replaced_by_a_user_folder_meanwhile_is_kept(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out) as tmp:
        (tmp / "x").write_text("1")
    target = prepare_output(out, force=True)
    (out / MARKER).unlink()
    with pytest.raises(OutputError, match="appeared"), atomic_output_dir(target):
        pass
    assert (out / "x").read_text() == "1"


def test_dangling_symlink_out_is_refused_and_nothing_created(tmp_path):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone" / "deeper")
    with pytest.raises(OutputError, match="symbolic link"):
        prepare_output(link)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link"]


def test_symlink_to_an_input_folder_is_refused(tmp_path, inputs):
    link = tmp_path / "alias"
    link.symlink_to(inputs["map"].parent)
    with pytest.raises(OutputError, match="input"):
        prepare_output(link, inputs=_guard_inputs(inputs), force=True)


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions")
def test_read_only_parent_is_one_error_and_leaves_nothing(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="cannot create"), atomic_output_dir(ro / "out"):
            pass
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_failure_removes_the_parents_it_created(tmp_path):
    with pytest.raises(RuntimeError), atomic_output_dir(tmp_path / "a" / "b" / "out"):
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_a_250_character_name_works(tmp_path):
    out = tmp_path / ("o" * 250)
    with atomic_output_dir(out) as tmp:
        (tmp / "f").write_text("x")
    assert (out / "f").read_text() == "x"
    with atomic_output_dir(prepare_output(out, force=True)) as tmp:
        (tmp / "g").write_text("y")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "g"]
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_too_long_input_and_out_names_are_one_line_errors(tmp_path):
    long_name = tmp_path / ("x" * 300) / "map.yaml"
    with pytest.raises(InputError, match="cannot be checked"):
        prepare_output(tmp_path / "out", inputs=[("--map", long_name)])
    with pytest.raises(OutputError, match="cannot be checked"):
        prepare_output(tmp_path / ("y" * 300))


SLOW_JOB = """
import argparse, sys, time
from pathlib import Path
import mapcal.cli as cli
from mapcal.atomic import atomic_output_dir

def run(args):
    with atomic_output_dir(Path("out")) as tmp:
        (tmp / "part").write_text("half")
        print("ready", flush=True)
        time.sleep(60)

def build(*args):
    p = argparse.ArgumentParser()
    p.set_defaults(func=run)
    return p

cli.build_parser = build
sys.exit(cli.main([]))
"""


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_a_run_cleans_up_and_is_one_line(tmp_path, sig, code):
    proc = subprocess.Popen([sys.executable, "-P", "-c", SLOW_JOB], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stdout.readline() == b"ready\n"
    assert any(p.name.startswith(".mapcal-tmp") for p in tmp_path.iterdir())
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code
    assert err.decode().count("\n") == 1 and b"Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_during_start_up_is_not_a_traceback(monkeypatch, capsys):
    from mapcal import cli

    def interrupted(*args: object) -> None:
        raise KeyboardInterrupt  # as if Ctrl-C arrived while the commands are imported

    monkeypatch.setattr(cli, "build_parser", interrupted)
    assert cli.main(["info", "x"]) == 130
    err = capsys.readouterr().err
    assert err.startswith("error: interrupted") and err.count("\n") == 1


# --------------------------------------------------------------------------- property test
PLACES = ["data", "data/maps", "data/maps/new", "data/new", "cfg", "cfg/x/y", ".", "..",
          "out", "fresh/out", "data/../out2", "link_to_maps", "link_to_maps/sub", "link_to_out"]


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(place=st.sampled_from(PLACES), force=st.booleans(), pre=st.sampled_from(
    ["none", "empty", "user", "mapcal"]), cwd=st.sampled_from([".", "data", "data/maps", "cfg"]))
def test_any_out_placement_leaves_the_inputs_byte_identical(tmp_path_factory, place, force, pre,
                                                            cwd):
    root = tmp_path_factory.mktemp("fuzz")
    maps = root / "data" / "maps"
    maps.mkdir(parents=True)
    (maps / "floor.pgm").write_bytes(b"P5 2 2 255\n\x00\xfe\xfe\x00")
    (maps / "map.yaml").write_text("image: floor.pgm\nresolution: 0.05\n")
    (root / "data" / "labels.yaml").write_text("labels: []\n")
    (root / "cfg").mkdir()
    (root / "cfg" / "p.yaml").write_text("a: 1\n")
    (root / "link_to_maps").symlink_to(maps)
    (root / "out").mkdir()
    (root / "link_to_out").symlink_to(root / "out")
    target_dir = (root / place).resolve() if place != "link_to_out" else root / "out"
    if pre != "none" and not target_dir.exists() and target_dir.parent.exists():
        target_dir.mkdir()
    user_made = pre == "user" and target_dir.is_dir()
    if pre in ("user", "mapcal") and target_dir.is_dir():
        (target_dir / "old.txt").write_text("old")
        if pre == "mapcal":
            (target_dir / MARKER).write_text("")
    inputs = {"--map": maps / "map.yaml", "--labels": root / "data" / "labels.yaml",
              "--params": root / "cfg" / "p.yaml"}
    protected = {k: v.read_bytes() for k, v in inputs.items()}
    protected["image"] = (maps / "floor.pgm").read_bytes()
    old_cwd = os.getcwd()
    os.chdir(root / cwd)
    try:
        try:
            target = prepare_output(os.path.relpath(root / place), inputs=[
                *with_images("--map", inputs["--map"]), *inputs.items()], force=force)
        except (OutputError, InputError):
            target = None
        if target is not None:
            with atomic_output_dir(target) as tmp:
                (tmp / "result.txt").write_text("new")
    finally:
        os.chdir(old_cwd)
    assert {k: v.read_bytes() for k, v in inputs.items()} | {
        "image": (maps / "floor.pgm").read_bytes()} == protected
    if target is not None:
        out = target.path
        assert (out / "result.txt").read_text() == "new"
        folders = [maps, root / "data", root / "cfg"]
        assert not any(out == f or f in out.parents or out in f.parents for f in folders)
        assert out != (root / cwd).resolve() and out not in (root / cwd).resolve().parents
        if user_made:  # a folder of the user's is never replaced, with or without --force
            assert out != target_dir.resolve()
    leftovers = [p for p in root.rglob(".mapcal-*") if p.name != MARKER]
    assert leftovers == []


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_unwritable_location_is_one_error_even_for_root(capsys):
    # /proc refuses new folders for every user, root included
    code = main(["synth", "--width", "9", "--height", "7", "--out", "/proc/mapcal-out"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "/proc/mapcal-out" in err
    assert not os.path.exists("/proc/mapcal-out")
