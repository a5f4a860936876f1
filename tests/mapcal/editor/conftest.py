"""Fixtures of the layout-editor tests: the demo plan copied into a temporary folder, and a server."""

from __future__ import annotations

import shutil
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from mapcal.editor.server import EditorServer, open_editor


@pytest.fixture()
def demo_layout(repo_dir: Path, tmp_path: Path) -> Path:
    """maps/demo/layout.yaml and its floor.png copied into tmp_path (the repository's stay untouched)."""
    folder = tmp_path / "plan"
    folder.mkdir()
    for name in ("layout.yaml", "floor.png"):
        shutil.copy(repo_dir / "maps" / "demo" / name, folder / name)
    return folder / "layout.yaml"


def start_server(server: EditorServer) -> threading.Thread:
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    return thread


@pytest.fixture()
def editor(demo_layout: Path) -> Iterator[EditorServer]:
    """An editor on the demo layout, serving in a thread on a free port of 127.0.0.1."""
    server = open_editor(demo_layout)
    thread = start_server(server)
    yield server
    server.shutdown()
    server.server_close()
    thread.join(5)


@pytest.fixture()
def serve() -> Iterator[Callable[..., EditorServer]]:
    """serve(layout, **open_editor kwargs) -> a running server; all are stopped after the test."""
    running: list[EditorServer] = []

    def _serve(layout: Path, **kwargs: Any) -> EditorServer:
        server = open_editor(layout, **kwargs)
        start_server(server)
        running.append(server)
        return server

    yield _serve
    for server in running:
        server.shutdown()
        server.server_close()
