"""Issue 10's blow-ups on tiny inputs: each is refused fast with one clear error.

Alias bombs, image headers that announce huge images (TIFF, a JPEG whose
frame header lies past 64 KiB), truncated JPEGs, libpng's own error line,
CSV fields over 128 KiB or quoted across lines, memory estimates, unbounded
reprs, numbers that overflow. Big-input measurements are in
``benchmarks/resources.py``.
"""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib

import cv2
import numpy as np
import pytest

from mapcal.cli import main
from mapcal.errors import InputError, SizeLimitError, short_repr
from mapcal.imageio import default_max_pixels, image_size_from_header, load_yaml_mapping, read_image
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.memory import check_memory, max_memory

MAP_YAML = "image: {img}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n" \
           "occupied_thresh: 0.65\nfree_thresh: 0.196\n"


def alias_bomb(levels: int = 9) -> str:
    """A 'billion laughs' document of a few hundred bytes (9**9 strings when expanded)."""
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("extra", ["image: m.png\n", "labels:\n  - {id: A, pose: [0, 0]}\n",
                                   "robot_radius: 0.1\n"])
def test_alias_bomb_is_refused(tmp_path, extra):
    text = extra + alias_bomb()
    assert len(text.encode()) < 600
    p = tmp_path / "bomb.yaml"
    p.write_text(text)
    with pytest.raises(SizeLimitError, match="alias"):
        load_yaml_mapping(p)


def test_small_aliases_still_load(tmp_path):
    p = tmp_path / "ok.yaml"
    p.write_text("base: &b {inflation_radius: 0.5}\nlocal: *b\nglobal: *b\n")
    assert load_yaml_mapping(p)["global"] == {"inflation_radius": 0.5}


@pytest.mark.parametrize("cmd", [["info", "{p}"], ["export", "{p}", "--format", "ros1", "--out", "{o}"]])
def test_alias_bomb_cli_is_one_line(tmp_path, capsys, cmd):
    (tmp_path / "in").mkdir()
    p = tmp_path / "in" / "m.yaml"
    p.write_text("image: m.png\n" + alias_bomb())
    code = main([a.format(p=p, o=tmp_path / "out") for a in cmd])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "alias" in err and len(err) < 400


def test_short_repr_is_bounded():
    assert len(short_repr("x" * 100_000)) < 120
    assert len(short_repr(list(range(100_000)))) < 120
    assert len(short_repr(10 ** 400)) < 120
    assert short_repr("D49") == "'D49'"


def test_cli_message_never_echoes_100_kb(tmp_path, capsys):
    code = main(["route", "--map", str(tmp_path / "m.yaml"), "--from", "0,0", "--to", "1" * 100_000])
    err = capsys.readouterr().err
    assert code == 2 and len(err) < 2100


# --------------------------------------------------------------------------- image headers
def _tiff_header(w: int, h: int) -> bytes:
    entries = [(256, 4, 1, w), (257, 4, 1, h), (258, 3, 1, 8), (262, 3, 1, 1)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries)
    return b"II*\x00" + struct.pack("<I", 8) + ifd + b"\x00\x00\x00\x00"


def test_tiff_announcing_a_huge_image_is_refused_before_decoding(tmp_path):
    p = tmp_path / "bomb.tif"
    p.write_bytes(_tiff_header(100_000, 100_000) + b"\x00" * 1024)
    assert image_size_from_header(p) == (100_000, 100_000)
    with pytest.raises(SizeLimitError, match="100000x100000"):
        read_image(p)


def test_real_tiff_size_is_read(tmp_path):
    p = tmp_path / "small.tif"
    cv2.imwrite(str(p), np.zeros((7, 11), np.uint8))
    assert image_size_from_header(p) == (11, 7)
    assert read_image(p).shape == (7, 11)


def _jpeg(w: int, h: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", np.full((h, w), 200, np.uint8))
    assert ok
    return buf.tobytes()


def test_jpeg_frame_header_after_64_kib_is_found(tmp_path):
    data = _jpeg(13, 9)
    app = b"\xff\xe1" + struct.pack(">H", 65535) + b"\x00" * 65533   # two maximal APP1 segments
    p = tmp_path / "late.jpg"
    p.write_bytes(data[:2] + app + app + data[2:])
    assert image_size_from_header(p) == (13, 9)
    assert read_image(p).shape == (9, 13)


def test_jpeg_bomb_with_late_frame_header_is_refused(tmp_path, monkeypatch):
    data = _jpeg(64, 64)
    app = b"\xff\xe1" + struct.pack(">H", 65535) + b"\x00" * 65533
    p = tmp_path / "late.jpg"
    p.write_bytes(data[:2] + app + app + data[2:])
    monkeypatch.setenv("MAPCAL_MAX_PIXELS", "1000")
    with pytest.raises(SizeLimitError, match="64x64"):
        read_image(p)


def test_truncated_jpeg_is_refused(tmp_path):
    data = _jpeg(200, 150)
    p = tmp_path / "half.jpg"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="truncated JPEG"):
        read_image(p)


@pytest.mark.parametrize("ext", [".webp", ".png", ".bmp", ".pgm", ".tif"])
def test_header_size_matches_the_decoder(tmp_path, ext):
    p = tmp_path / f"img{ext}"
    if not cv2.imwrite(str(p), np.full((5, 17), 100, np.uint8)):
        pytest.skip(f"this OpenCV build cannot write {ext}")
    assert image_size_from_header(p) == (17, 5)


def test_unknown_format_is_refused_without_decoding(tmp_path):
    p = tmp_path / "m.exr"
    p.write_bytes(b"v/1\x01" + b"\x00" * 100)
    with pytest.raises(InputError, match="size cannot be read"):
        read_image(p)


def _png_with_bad_crc() -> bytes:
    raw = b"".join(b"\x00" + bytes([200] * 8) for _ in range(8))
    ihdr = struct.pack(">IIBBBBB", 8, 8, 8, 0, 0, 0, 0)
    idat = zlib.compress(raw)

    def chunk(tag: bytes, body: bytes, crc: int | None = None) -> bytes:
        c = zlib.crc32(tag + body) if crc is None else crc
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", c)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat, crc=1)
            + chunk(b"IEND", b""))


def test_libpng_error_line_is_not_printed_before_ours(tmp_path):
    (tmp_path / "m.png").write_bytes(_png_with_bad_crc())
    (tmp_path / "m.yaml").write_text(MAP_YAML.format(img="m.png"))
    proc = subprocess.run([sys.executable, "-P", "-m", "mapcal", "info", str(tmp_path / "m.yaml")],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: "), proc.stderr
    assert "libpng error" not in proc.stderr


# --------------------------------------------------------------------------- memory
def test_memory_limit_from_the_environment(monkeypatch):
    monkeypatch.setenv("MAPCAL_MAX_MEMORY", "512M")
    assert max_memory() == 512 << 20
    for bad in ("nonsense", "0", "-5", "0.1"):   # a limit set wrong is said, not ignored
        monkeypatch.setenv("MAPCAL_MAX_MEMORY", bad)
        with pytest.raises(InputError, match=f"MAPCAL_MAX_MEMORY must be .* got '{bad}'"):
            max_memory()
    monkeypatch.setenv("MAPCAL_MAX_MEMORY", " ")
    assert 0 < max_memory() <= 8 << 30
    for bad in ("abc", "0", "-3", "1.5"):
        monkeypatch.setenv("MAPCAL_MAX_PIXELS", bad)
        with pytest.raises(InputError, match=f"MAPCAL_MAX_PIXELS must be .* got '{bad}'"):
            default_max_pixels()
    monkeypatch.delenv("MAPCAL_MAX_PIXELS")
    assert default_max_pixels() == 400_000_000
    monkeypatch.setenv("MAPCAL_MAX_MEMORY", "1K")
    with pytest.raises(SizeLimitError, match=r"2\.0 KiB.*1\.0 KiB.*MAPCAL_MAX_MEMORY"):
        check_memory(2048, "a step")


def test_decoding_is_refused_above_the_memory_limit(tmp_path, monkeypatch):
    p = tmp_path / "m.png"
    cv2.imwrite(str(p), np.zeros((100, 100), np.uint8))
    monkeypatch.setenv("MAPCAL_MAX_MEMORY", "10K")
    with pytest.raises(SizeLimitError, match="decoding the 100x100"):
        read_image(p)


# --------------------------------------------------------------------------- streams
VLP_HEAD = "t,landmark_id,x,y\n"


def test_csv_field_over_128_kib_is_one_error(tmp_path):
    p = tmp_path / "v.csv"
    p.write_text(VLP_HEAD + "0.0,1,1.0,2.0\n" + '0.1,"' + "x" * 140_000 + '",1.0,2.0\n')
    with pytest.raises(InputError, match="line 3.*128 KiB"):
        read_vlp_csv(p)


def test_csv_quoted_across_lines_is_one_error(tmp_path):
    p = tmp_path / "v.csv"
    p.write_text(VLP_HEAD + '0.0,"1\n2",1.0,2.0\n0.1,1,1.0,2.0\n')
    with pytest.raises(InputError, match="line 2: a quoted field continues"):
        read_vlp_csv(p)


def test_chunked_reading_equals_the_row_by_row_result(tmp_path, monkeypatch):
    import mapcal.keypoints as kp

    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 100, 500))
    rows = [f"{float(ti)!r},{int(i) % 7},{float(x)!r},{float(y)!r}" for ti, i, x, y in
            zip(t, rng.integers(0, 50, 500), rng.normal(size=500), rng.normal(size=500), strict=True)]
    p = tmp_path / "v.csv"
    p.write_text(VLP_HEAD + "# a comment\n\n" + "\n".join(rows) + "\n")
    whole = read_vlp_csv(p)
    monkeypatch.setattr(kp, "CHUNK_ROWS", 7)
    chunked = read_vlp_csv(p)
    assert np.array_equal(whole.t, chunked.t) and np.array_equal(whole.xy, chunked.xy)
    assert list(whole.landmark_id) == list(chunked.landmark_id)
    assert np.array_equal(whole.t, t) and np.allclose(whole.xy[:, 0], [float(r.split(",")[2]) for r in rows])
    tum = tmp_path / "s.tum"
    tum.write_text("".join(f"{float(ti)!r} {float(ti)!r} 0 0 0 0 0 1\n" for ti in t))
    monkeypatch.setattr(kp, "CHUNK_ROWS", 11)
    slam = read_slam_poses(tum)
    assert np.array_equal(slam.t, t) and np.array_equal(slam.pose[:, 0], t)


@pytest.mark.parametrize("cell", ["1" * 400, "1e309", "-1e400"])
def test_overflowing_stream_numbers_are_named(tmp_path, cell):
    p = tmp_path / "v.csv"
    p.write_text(VLP_HEAD + f"0.0,1,{cell},2.0\n")
    with pytest.raises(InputError, match="line 2, column 'x'"):
        read_vlp_csv(p)


def test_slam_positions_near_1e296_are_refused(tmp_path):
    p = tmp_path / "s.tum"
    p.write_text("0.0 1 2 0 0 0 0 1\n0.1 1e296 2 0 0 0 0 1\n")
    with pytest.raises(InputError, match="row 2.*more than 1e\\+07 m"):
        read_slam_poses(p)
    v = tmp_path / "v.csv"
    v.write_text(VLP_HEAD + "0.0,1,1e296,2.0\n")
    with pytest.raises(InputError, match="row 1"):
        read_vlp_csv(v)


def test_400_digit_integer_in_a_map_field_exits_2(tmp_path, capsys):
    cv2.imwrite(str(tmp_path / "m.png"), np.full((4, 4), 254, np.uint8))
    (tmp_path / "m.yaml").write_text(MAP_YAML.format(img="m.png").replace("0.05", "1" * 400))
    code = main(["info", str(tmp_path / "m.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and len(err) < 600


def test_numpy_warnings_never_reach_stderr(monkeypatch, capsys):
    import argparse

    from mapcal import cli

    def noisy(args: argparse.Namespace) -> int:
        np.array([1.0]) / np.array([0.0])
        np.log(np.array([-1.0]))
        return 0

    def build(*args: object) -> argparse.ArgumentParser:
        p = argparse.ArgumentParser()
        p.set_defaults(func=noisy)
        return p

    monkeypatch.setattr(cli, "build_parser", build)
    assert cli.main([]) == 0
    assert capsys.readouterr().err == ""


def test_synth_plan_resolution_bound(tmp_path, capsys):
    code = main(["synth", "--plan-resolution", "0.001", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert code == 2 and "--plan-resolution" in err and "pixels" in err
    assert list(tmp_path.iterdir()) == []


def test_input_path_too_long_is_one_error(tmp_path, capsys):
    code = main(["info", str(tmp_path / ("x" * 300) / "m.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "cannot be opened" in err
