"""The editor's HTTP server (standard library ``http.server``) and :func:`run_editor`.

The server binds 127.0.0.1 only, answers each request in its own daemon
thread (:class:`http.server.ThreadingHTTPServer`), keeps no log file and
writes nothing but the layout. :func:`run_editor` serves until Ctrl-C
(SIGINT) or SIGTERM and then returns normally.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from types import FrameType
from typing import Any

from mapcal.editor.app import SECURITY_HEADERS, EditorApp, Response, error_response
from mapcal.editor.calibration_view import load_calibration_view
from mapcal.editor.document import LayoutDocument
from mapcal.errors import InputError
from mapcal.layout import parse_layout_mapping

#: The only address the editor listens on.
HOST = "127.0.0.1"

#: Seconds a connection may stay silent before the server drops it.
REQUEST_TIMEOUT_S = 30.0


class _Handler(BaseHTTPRequestHandler):
    """Adapts one HTTP request to :meth:`EditorApp.handle`."""

    server: EditorServer
    protocol_version = "HTTP/1.1"
    timeout = REQUEST_TIMEOUT_S

    def version_string(self) -> str:
        """The ``Server`` header: no Python version."""
        return "mapcal-edit"

    def _dispatch(self) -> None:
        headers = {k: v for k, v in self.headers.items()}
        try:
            response = self.server.app.handle(self.command, self.path, headers, self.rfile.read)
        except Exception as exc:
            traceback.print_exc(file=sys.stderr)
            response = error_response(500, f"internal error ({type(exc).__name__}); please report it")
        self._send(response)

    def _send(self, response: Response) -> None:
        self.send_response(response.status)
        self.send_header("Content-Type", response.content_type)
        self.send_header("Content-Length", str(len(response.body)))
        for key, value in {**SECURITY_HEADERS, **response.headers}.items():
            self.send_header(key, value)
        if response.close:
            self.send_header("Connection", "close")
            self.close_connection = True
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(response.body)

    do_GET = do_HEAD = do_PUT = do_POST = do_DELETE = do_PATCH = do_OPTIONS = _dispatch

    def log_message(self, format: str, *args: Any) -> None:
        """Keep request lines off the terminal: stdout carries only the URL line."""


class EditorServer(ThreadingHTTPServer):
    """A threading HTTP server on 127.0.0.1 serving one :class:`EditorApp`.

    Parameters
    ----------
    app : EditorApp
        The session.
    port : int
        TCP port; 0 picks a free one (see :attr:`url`).

    Raises
    ------
    InputError
        The port cannot be used.
    """

    daemon_threads = True
    allow_reuse_address = False

    def __init__(self, app: EditorApp, port: int = 0) -> None:
        self.app = app
        if not 0 <= port <= 65535:
            raise InputError(f"--port {port}: must be 0 (any free port) or 1..65535")
        try:
            super().__init__((HOST, port), _Handler)
        except OSError as exc:
            raise InputError(f"--port {port}: cannot listen on {HOST} ({exc.strerror}); "
                             "choose another port, or 0 for any free one") from exc

    @property
    def port(self) -> int:
        """The port listened on."""
        return int(self.server_address[1])

    @property
    def url(self) -> str:
        """The page's address, token included."""
        return f"http://{HOST}:{self.port}/?token={self.app.token}"


def open_editor(layout_path: str | os.PathLike[str], *, image_path: str | os.PathLike[str] | None = None,
                port: int = 0, calibration_dir: str | os.PathLike[str] | None = None,
                max_pixels: int | None = None, token: str | None = None) -> EditorServer:
    """Open a layout for editing and bind the server (not yet serving).

    Parameters
    ----------
    layout_path : path-like
        ``layout.yaml`` to edit (created when missing and ``image_path`` is given).
    image_path : path-like, optional
        The plan image (for a new layout).
    port : int
        TCP port on 127.0.0.1; 0 picks a free one.
    calibration_dir : path-like, optional
        A ``calibrate --out`` folder whose results the page shows; refused when
        it is the calibration of another floor plan, and its ``warnings`` name
        landmarks removed or moved since (:func:`~mapcal.editor.calibration_view.check_calibration_belongs`).
    max_pixels : int, optional
        Refuse larger plan images.
    token : str, optional
        Session token (default: random, 192 bits).

    Returns
    -------
    EditorServer
        Call ``serve_forever()`` (or :func:`run_editor`); :attr:`EditorServer.url` is the page.
    """
    document = LayoutDocument(layout_path, image_path, max_pixels=max_pixels)
    calibration = None
    if calibration_dir is not None:
        from mapcal.imageio import load_yaml_mapping
        fields = parse_layout_mapping(load_yaml_mapping(document.path, what="layout"),
                                      document.path.parent, document.where, source=document.path)
        calibration = load_calibration_view(calibration_dir, fields,
                                            image_size=(document.image.width, document.image.height),
                                            layout_name=str(layout_path))
    return EditorServer(EditorApp(document, calibration, token=token), port)


def serve_until_stopped(server: EditorServer, on_ready: Callable[[str], None] | None = None) -> None:
    """Serve until Ctrl-C or SIGTERM, then close the socket and return.

    ``on_ready(url)`` is called once the socket listens, before serving. Signal
    handlers are installed only when called from the main thread, and restored after.
    """
    previous: Any = None
    in_main = threading.current_thread() is threading.main_thread()

    def _stop(signum: int, frame: FrameType | None) -> None:
        threading.Thread(target=server.shutdown, daemon=True).start()

    if in_main:
        previous = signal.signal(signal.SIGTERM, _stop)
    try:
        if on_ready is not None:
            on_ready(server.url)
        server.serve_forever(poll_interval=0.25)
    except KeyboardInterrupt:
        pass
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)
        server.server_close()
        server.app.document.close()


def run_editor(layout_path: str | os.PathLike[str], *, image_path: str | os.PathLike[str] | None = None,
               port: int = 0, calibration_dir: str | os.PathLike[str] | None = None,
               max_pixels: int | None = None,
               on_ready: Callable[[str], None] | None = None,
               on_warning: Callable[[str], None] | None = None) -> None:
    """``mapcal edit``: open the layout, serve the editor until Ctrl-C / SIGTERM.

    Parameters are those of :func:`open_editor`; ``on_warning(line)`` is called for
    each warning about the calibration (landmarks removed or moved since it was
    made) before serving, and ``on_ready(url)`` once the page can be loaded (the
    command line prints the URL and opens a browser).

    Raises
    ------
    InputError
        Invalid layout, missing image, unusable port or calibration folder, or a
        calibration of another floor plan.
    OutputError
        The layout's folder is not writable.
    """
    server = open_editor(layout_path, image_path=image_path, port=port,
                         calibration_dir=calibration_dir, max_pixels=max_pixels)
    calibration = server.app.calibration
    if on_warning is not None and calibration is not None:
        for line in calibration["warnings"]:
            on_warning(line)
    serve_until_stopped(server, on_ready)
