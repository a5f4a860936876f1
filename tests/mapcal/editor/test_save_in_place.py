"""Saving edits the user's file in place: through a symbolic link, keeping its permissions.

The reproduction of the review: ``ed/layout.yaml`` a link to ``real/layout.yaml`` (mode 600),
served by ``mapcal edit``, GET /api/layout and PUT back. The link must stay a link, the
target get the new text, the mode stay 600, and no temporary file be left in either folder.
A failed save leaves the old file as it was.
"""

from __future__ import annotations

import http.client
import json
import os
import shutil
import stat
from pathlib import Path

import pytest

from mapcal.atomic import atomic_replace_file
from mapcal.editor.document import LayoutDocument
from mapcal.errors import OutputError


def _request(server, method: str, body: bytes | None = None,
             headers: dict[str, str] | None = None) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        conn.request(method, "/api/layout", body=body,
                     headers={"X-Mapcal-Token": server.app.token, **(headers or {})})
        resp = conn.getresponse()
        return resp.status, resp.read()
    finally:
        conn.close()


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture()
def linked_layout(demo_layout: Path) -> tuple[Path, Path]:
    """(link, target): ed/layout.yaml -> ../real/layout.yaml (mode 600, naming ../ed/floor.png)."""
    root = demo_layout.parent.parent
    (root / "real").mkdir()
    (root / "ed").mkdir()
    shutil.copy(demo_layout.parent / "floor.png", root / "ed" / "floor.png")
    target = root / "real" / "layout.yaml"
    target.write_text(demo_layout.read_text().replace("image: floor.png", "image: ../ed/floor.png"))
    target.chmod(0o600)
    link = root / "ed" / "layout.yaml"
    link.symlink_to(Path("..") / "real" / "layout.yaml")
    return link, target


def _put(server, layout: dict) -> int:
    status, _ = _request(server, "PUT", json.dumps(layout).encode(),
                         {"Content-Type": "application/json"})
    return status


def test_save_through_a_link_keeps_the_link_and_the_mode(serve, linked_layout):
    link, target = linked_layout
    server = serve(link)
    status, body = _request(server, "GET")
    assert status == 200
    layout = json.loads(body)
    assert _put(server, layout) == 200  # unchanged, as the reviewer did
    layout["landmarks"][0]["pixel"] = [12.5, 34.25]
    assert _put(server, layout) == 200
    assert link.is_symlink() and os.readlink(link) == os.path.join("..", "real", "layout.yaml")
    assert "pixel: [12.5, 34.25]" in target.read_text()
    assert _mode(target) == 0o600
    assert sorted(p.name for p in link.parent.iterdir()) == ["floor.png", "layout.yaml"]
    assert [p.name for p in target.parent.iterdir()] == ["layout.yaml"]


@pytest.mark.parametrize("octal", ["600", "640", "660", "664"])
def test_save_keeps_a_plain_files_mode(demo_layout, octal):
    mode = int(octal, 8)  # none of them is 644, the mode umask 022 would give a new file
    demo_layout.chmod(mode)
    old = os.umask(0o022)
    try:
        doc = LayoutDocument(demo_layout)
        data = doc.read()
        data["labels"][0]["yaw_deg"] = 12.0
        doc.save(data)
    finally:
        os.umask(old)
    assert _mode(demo_layout) == mode and "yaw_deg: 12.0" in demo_layout.read_text()


def test_a_chain_of_links_is_followed_to_the_file(tmp_path):
    (tmp_path / "a").mkdir()
    real = tmp_path / "a" / "f.yaml"
    real.write_bytes(b"old\n")
    real.chmod(0o640)
    (tmp_path / "mid").symlink_to(real)
    (tmp_path / "top").symlink_to("mid")
    assert atomic_replace_file(tmp_path / "top", b"new\n") == real
    assert real.read_bytes() == b"new\n" and _mode(real) == 0o640
    assert os.readlink(tmp_path / "top") == "mid" and (tmp_path / "mid").is_symlink()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="only root may give a file to another owner")
def test_owner_and_group_are_kept_where_allowed(tmp_path):
    f = tmp_path / "f.yaml"
    f.write_bytes(b"old\n")
    os.chown(f, 4321, 4322)
    atomic_replace_file(f, b"new\n")
    st = os.stat(f)
    assert (st.st_uid, st.st_gid) == (4321, 4322) and f.read_bytes() == b"new\n"


def test_a_new_file_gets_the_umask_mode(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_replace_file(tmp_path / "new.yaml", b"x\n")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "new.yaml") == 0o640


def test_a_failed_save_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    (tmp_path / "real").mkdir()
    real = tmp_path / "real" / "f.yaml"
    real.write_bytes(b"old\n")
    real.chmod(0o600)
    (tmp_path / "link").symlink_to(real)

    def no_space(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(OutputError, match="No space left.*left as it was"):
        atomic_replace_file(tmp_path / "link", b"new\n")
    assert real.read_bytes() == b"old\n" and _mode(real) == 0o600
    assert [p.name for p in (tmp_path / "real").iterdir()] == ["f.yaml"]
    assert (tmp_path / "link").is_symlink()


def test_a_link_to_a_folder_is_refused(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "d")
    with pytest.raises(OutputError, match="not a regular file"):
        atomic_replace_file(tmp_path / "link", b"x")
    assert list((tmp_path / "d").iterdir()) == []


def test_editor_refuses_a_link_whose_targets_folder_is_read_only(linked_layout):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    link, target = linked_layout
    target.parent.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="not writable"):
            LayoutDocument(link)
    finally:
        target.parent.chmod(0o755)
