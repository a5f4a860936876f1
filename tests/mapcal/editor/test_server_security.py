"""The editor's HTTP surface: token, paths, limits, content types, headers, bind address.

Each test talks to a real server (in-process, port 0) over a socket with http.client, so the
status codes are those a browser or an outside check would see.
"""

from __future__ import annotations

import http.client
import json
import socket
from pathlib import Path

import pytest

from mapcal.editor.app import MAX_BODY_BYTES
from mapcal.editor.server import EditorServer


def request(server: EditorServer, method: str, target: str, body: bytes | None = None,
            headers: dict[str, str] | None = None) -> tuple[int, dict[str, str], bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        conn.request(method, target, body=body, headers=headers or {})
        resp = conn.getresponse()
        return resp.status, {k.lower(): v for k, v in resp.getheaders()}, resp.read()
    finally:
        conn.close()


def tok(server: EditorServer) -> dict[str, str]:
    return {"X-Mapcal-Token": server.app.token}


def test_url_line_names_loopback_and_a_long_token(editor):
    assert editor.url == f"http://127.0.0.1:{editor.port}/?token={editor.app.token}"
    assert editor.server_address[0] == "127.0.0.1"
    assert len(editor.app.token) >= 22  # token_urlsafe(16) = 128 bits is 22 characters


def test_binds_loopback_only(editor):
    """The socket listens on 127.0.0.1 alone: 127.0.0.2 (also loopback on Linux) is refused."""
    assert editor.socket.getsockname()[0] == "127.0.0.1"
    socket.create_connection(("127.0.0.1", editor.port), timeout=2).close()
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.2", editor.port), timeout=2).close()


@pytest.mark.parametrize("target", ["/", "/api/layout", "/api/image", "/editor.js", "/nope"])
def test_every_path_needs_the_token(editor, target):
    status, _, body = request(editor, "GET", target)
    assert status == 403 and "token" in json.loads(body)["error"]
    token = editor.app.token
    wrong = ("A" if token[0] != "A" else "B") + token[1:]  # one character off
    status, _, _ = request(editor, "GET", target, headers={"X-Mapcal-Token": wrong})
    assert status == 403
    status, _, _ = request(editor, "GET", target + "?token=" + token[:-1])
    assert status == 403
    status, _, _ = request(editor, "GET", target + "?token=" + token + "x")
    assert status == 403


def test_token_as_query_or_header(editor):
    assert request(editor, "GET", f"/api/layout?token={editor.app.token}")[0] == 200
    assert request(editor, "GET", "/api/layout", headers=tok(editor))[0] == 200


def test_put_without_token_changes_nothing(editor, demo_layout):
    before = demo_layout.read_bytes()
    status, _, _ = request(editor, "PUT", "/api/layout", b"{}", {"Content-Type": "application/json"})
    assert status == 403 and demo_layout.read_bytes() == before


@pytest.mark.parametrize("target", [
    "/../layout.yaml", "/layout.yaml", "/floor.png", "/api/../layout.yaml", "/static/editor.js",
    "/%2e%2e/%2e%2e/etc/passwd", "/api/image/../../layout.yaml", "//etc/passwd", "/api/layout/",
    "/editor.js/../../../../etc/passwd", "/api/Layout", "/index.html%00.js"])
def test_other_paths_are_404(editor, target):
    status, _, body = request(editor, "GET", target, headers=tok(editor))
    assert status == 404, target
    assert b"root:" not in body and b"landmarks" not in body


def test_pages_and_api_answer(editor, demo_layout):
    status, headers, body = request(editor, "GET", "/", headers=tok(editor))
    assert status == 200 and headers["content-type"].startswith("text/html")
    assert editor.app.token.encode() in body and b"<script>" not in body  # no inline script
    status, headers, body = request(editor, "GET", "/editor.js", headers=tok(editor))
    assert status == 200 and "javascript" in headers["content-type"]
    status, headers, body = request(editor, "GET", "/api/image", headers=tok(editor))
    assert status == 200 and headers["content-type"] == "image/png"
    assert body == (demo_layout.parent / "floor.png").read_bytes()
    status, _, body = request(editor, "GET", "/api/calibration", headers=tok(editor))
    assert status == 200 and json.loads(body) is None


def test_every_response_has_a_restrictive_csp(editor):
    for target, headers in (("/", tok(editor)), ("/api/layout", tok(editor)), ("/nope", tok(editor)),
                            ("/", {})):
        _, got, _ = request(editor, "GET", target, headers=headers)
        csp = got["content-security-policy"]
        assert "default-src 'self'" in csp and "script-src 'self'" in csp
        assert "unsafe-inline" not in csp and "unsafe-eval" not in csp and "http" not in csp
        assert got["x-content-type-options"] == "nosniff" and got["referrer-policy"] == "no-referrer"


def test_big_body_is_413_and_file_unchanged(editor, demo_layout):
    before = demo_layout.read_bytes()
    body = b'{"image": "floor.png", "landmarks": [], "labels": [], "pad": "' + \
        b"x" * MAX_BODY_BYTES + b'"}'
    status, _, reply = request(editor, "PUT", "/api/layout", body,
                               {**tok(editor), "Content-Type": "application/json"})
    assert status == 413 and "limit" in json.loads(reply)["error"]
    assert demo_layout.read_bytes() == before


@pytest.mark.parametrize("ctype", [None, "text/plain", "application/x-www-form-urlencoded",
                                   "multipart/form-data; boundary=x", "application/yaml"])
def test_put_takes_only_json(editor, demo_layout, ctype):
    before = demo_layout.read_bytes()
    headers = tok(editor) if ctype is None else {**tok(editor), "Content-Type": ctype}
    status, _, _ = request(editor, "PUT", "/api/layout", b'{"image": "floor.png"}', headers)
    assert status == 415 and demo_layout.read_bytes() == before


@pytest.mark.parametrize("body", [b"not json", b'{"image": "floor.png",', b"\xff\xfe", b"[1, 2]",
                                  b'{"image": "floor.png", "free_thresh": NaN}',
                                  b'{"image": "floor.png", "image": "floor.png"}', b"[" * 100000])
def test_bad_json_is_400_and_file_unchanged(editor, demo_layout, body):
    before = demo_layout.read_bytes()
    status, _, reply = request(editor, "PUT", "/api/layout", body,
                               {**tok(editor), "Content-Type": "application/json; charset=utf-8"})
    assert status == 400 and json.loads(reply)["error"]
    assert demo_layout.read_bytes() == before


def test_wrong_methods_are_405(editor):
    for method, target in (("POST", "/api/layout"), ("DELETE", "/api/layout"), ("PUT", "/api/image"),
                           ("POST", "/")):
        status, headers, _ = request(editor, method, target, b"{}",
                                     {**tok(editor), "Content-Type": "application/json"})
        assert status == 405 and "allow" in headers, (method, target)


def test_no_files_left_beside_the_layout(editor, demo_layout):
    """Saves, refusals and reads leave only the layout and the image in the folder."""
    ok = request(editor, "GET", "/api/layout", headers=tok(editor))[2]
    hdr = {**tok(editor), "Content-Type": "application/json"}
    assert request(editor, "PUT", "/api/layout", ok, hdr)[0] == 200
    assert request(editor, "PUT", "/api/layout", b'{"image": 3}', hdr)[0] == 400
    assert sorted(p.name for p in demo_layout.parent.iterdir()) == ["floor.png", "layout.yaml"]


def test_port_in_use_is_a_clear_error(editor, demo_layout: Path):
    from mapcal.editor.server import open_editor
    from mapcal.errors import InputError

    with pytest.raises(InputError, match=f"--port {editor.port}: cannot listen"):
        open_editor(demo_layout, port=editor.port)
